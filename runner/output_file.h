// Results go to a named file or to standard output (never mixed with diagnostics).
#pragma once

#include <stdexcept>
#include <string>
#include <string_view>

namespace cyclo {

// Standard output could not be written (a full disk, a closed pipe): the command's edge
// ends quietly on a closed pipe (EPIPE), with exit code 2 on any other error.
struct StdoutError : std::runtime_error {
  explicit StdoutError(int error);
  int error;  // errno
};

// Writes `text` to standard output, after whatever stdio still buffers; StdoutError on failure.
void write_stdout(std::string_view text);

// A file written whole or not at all: the text goes to a temporary file of a unique name
// beside `path` and commit() renames it to `path`, so that an interrupted write never
// leaves half a file and a failed one (or one never committed) leaves the old file as it
// was. A symlink is followed (its target is written, the link stays); a FIFO or character
// device is written in place; an existing file keeps its permission bits; "" or "-" is
// standard output. Never writes over a SQLite database (by its header), nor the -wal or
// -shm beside one. InputError on failure (a directory, a full disk).
class OutputFile {
 public:
  explicit OutputFile(const std::string& path);
  ~OutputFile();  // removes the temporary file unless committed
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  // Appends text (buffered, so that many small writes are cheap). The first failure is
  // kept for commit() to report; failed() says whether one happened, e.g. to stop early.
  void write(std::string_view text);
  bool failed() const { return error_ != 0; }
  // Writes what is buffered and closes the file; InputError on any failure so far. Two
  // files put in place together are both closed before either is committed.
  void close();
  // close(), then puts the file in place; InputError on failure.
  void commit();

 private:
  void flush();
  [[noreturn]] void fail(const std::string& why);

  std::string path_;    // as given, for messages
  std::string target_;  // the file meant, symlinks followed ("" for a FIFO, device, stdout)
  std::string tmp_;     // the temporary beside it ("" when written in place)
  int fd_ = -1;
  std::string buffer_;
  int error_ = 0;  // errno of the first failure
  bool done_ = false;
};

// Writes `text` to `path` through an OutputFile.
void write_output(const std::string& path, std::string_view text);

// InputError when the output `path` would overwrite the database `db` (the same file, or
// its -wal or -shm): a results file must never replace the results.
void refuse_output_over_database(const std::string& path, const std::string& db);

}  // namespace cyclo
