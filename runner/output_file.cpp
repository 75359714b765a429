#include "runner/output_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fmt/format.h>

#include "runner/errors.h"

namespace cyclo {

namespace fs = std::filesystem;

namespace {

// Writes all of `text` to `fd`; false (errno set) on failure.
bool write_all(int fd, std::string_view text) {
  while (!text.empty()) {
    const ssize_t n = ::write(fd, text.data(), text.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    text.remove_prefix(static_cast<size_t>(n));
  }
  return true;
}

void write_stdout(std::string_view text) {
  // Whatever stdio still buffers goes first, in order.
  if (std::fflush(stdout) != 0 || !write_all(STDOUT_FILENO, text))
    throw InputError(fmt::format("standard output: cannot write: {}", std::strerror(errno)));
}

}  // namespace

void write_output(const std::string& path, std::string_view text) {
  if (path.empty() || path == "-") return write_stdout(text);
  std::error_code ec;
  if (fs::is_directory(path, ec) || path.ends_with('/'))
    throw InputError(fmt::format("{}: a directory, expected the path of a file to write", path));
  // mkstemp: a name no one else uses (never a user's own PATH.tmp), in the same directory
  // so that the rename is atomic.
  std::string tmp = path + ".XXXXXX";
  const int fd = mkstemp(tmp.data());
  if (fd < 0) throw InputError(fmt::format("{}: cannot write the file: {}", path, std::strerror(errno)));
  const mode_t mask = umask(0);
  umask(mask);
  // mkstemp creates it 0600; the file should have the mode any new file gets.
  int err = fchmod(fd, 0666 & ~mask) != 0 || !write_all(fd, text) ? errno : 0;
  if (::close(fd) != 0 && !err) err = errno;
  if (!err) {
    fs::rename(tmp, path, ec);
    if (!ec) return;
  }
  const std::string why = err ? std::strerror(err) : ec.message();
  fs::remove(tmp, ec);
  throw InputError(fmt::format("{}: cannot write the file: {}", path, why));
}

void refuse_output_over_database(const std::string& path, const std::string& db) {
  if (path.empty() || path == "-") return;
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string file = db + suffix;
    std::error_code ec1, ec2;
    // equivalent() for existing files (a hard link is the same file too), else by name
    // (absolute first: weakly_canonical leaves a relative path of missing files relative).
    const bool same =
        fs::exists(path, ec1) && fs::exists(file, ec2)
            ? fs::equivalent(path, file, ec1)
            : fs::weakly_canonical(fs::absolute(path, ec1), ec1) ==
                      fs::weakly_canonical(fs::absolute(file, ec2), ec2) &&
                  !ec1 && !ec2;
    if (same)
      throw InputError(fmt::format(
          "-o {}: that is {}, the database being read: name another output file", path, file));
  }
}

}  // namespace cyclo
