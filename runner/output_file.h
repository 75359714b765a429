// Results go to a named file or to standard output (never mixed with diagnostics).
#pragma once

#include <string>
#include <string_view>

namespace cyclo {

// Writes `text` to `path` ("" or "-" = standard output), via a temporary file of a unique
// name beside it and a rename, so that an interrupted write never leaves half a file and
// a failed one leaves nothing; InputError on failure (a directory, a full disk, a closed
// standard output). A symlink is followed (its target is written, the link stays); a FIFO
// or character device is written in place; an existing file keeps its permission bits.
// Never writes over a SQLite database (by its header), nor the -wal or -shm beside one.
void write_output(const std::string& path, std::string_view text);

// InputError when the output `path` would overwrite the database `db` (the same file, or
// its -wal or -shm): a results file must never replace the results.
void refuse_output_over_database(const std::string& path, const std::string& db);

}  // namespace cyclo
