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

constexpr char kSqliteHeader[16] = {'S', 'Q', 'L', 'i', 't', 'e', ' ', 'f',
                                    'o', 'r', 'm', 'a', 't', ' ', '3', '\0'};

// Whether `file` is a regular file starting with the 16 bytes of the SQLite header.
bool is_sqlite_database(const std::string& file) {
  struct stat st;
  if (::stat(file.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) return false;
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK);
  if (fd < 0) return false;
  char head[sizeof kSqliteHeader];
  size_t got = 0;
  while (got < sizeof head) {
    const ssize_t n = ::read(fd, head + got, sizeof head - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<size_t>(n);
  }
  ::close(fd);
  return got == sizeof head && std::memcmp(head, kSqliteHeader, sizeof head) == 0;
}

// `path` with every symlink of its last component followed (a dangling one to the file it
// names, which a write creates): the file a write to `path` means.
fs::path resolve_target(const std::string& path) {
  fs::path target = path;
  for (int hops = 0; hops < 40; ++hops) {
    std::error_code ec;
    const fs::file_status st = fs::symlink_status(target, ec);
    if (ec || !fs::is_symlink(st)) return target;
    const fs::path link = fs::read_symlink(target, ec);
    if (ec) throw InputError(fmt::format("{}: cannot read the link: {}", path, ec.message()));
    target = link.is_absolute() ? link : target.parent_path() / link;
  }
  throw InputError(fmt::format("{}: cannot write the file: {}", path, std::strerror(ELOOP)));
}

}  // namespace

StdoutError::StdoutError(int err)
    : std::runtime_error(fmt::format("standard output: cannot write: {}", std::strerror(err))),
      error(err) {}

void write_stdout(std::string_view text) {
  // Whatever stdio still buffers goes first, in order.
  if (std::fflush(stdout) != 0 || !write_all(STDOUT_FILENO, text)) throw StdoutError(errno);
}

OutputFile::OutputFile(const std::string& path) : path_(path) {
  if (path.empty() || path == "-") {
    fd_ = STDOUT_FILENO;
    return;
  }
  if (path.ends_with('/'))
    throw InputError(fmt::format("{}: a directory, expected the path of a file to write", path));
  struct stat st;
  const bool exists = ::stat(path.c_str(), &st) == 0;  // through any symlinks
  if (!exists && errno != ENOENT)
    throw InputError(fmt::format("cannot access {}: {}", path, std::strerror(errno)));
  if (exists && S_ISDIR(st.st_mode))
    throw InputError(fmt::format("{}: a directory, expected the path of a file to write", path));
  // A FIFO or a device (/dev/null, /dev/stdout on a terminal or pipe) is written in place,
  // as a shell's `>` would, opened by its own name: magic links such as /proc/self/fd/1
  // name no path to resolve.
  if (exists && (S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode))) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
    if (fd_ < 0)
      throw InputError(fmt::format("{}: cannot write the file: {}", path, std::strerror(errno)));
    return;
  }
  if (exists && !S_ISREG(st.st_mode))
    throw InputError(fmt::format(
        "{}: not a regular file, FIFO or character device; name a file to write", path));
  // The file meant, symlinks followed: the temporary file goes beside it, and the link stays.
  if (exists) {
    std::error_code ec;
    target_ = fs::canonical(path, ec).string();
    if (ec) throw InputError(fmt::format("cannot access {}: {}", path, ec.message()));
  } else {
    target_ = resolve_target(path).string();
  }
  // No command writes over a database (nor over the -wal or -shm file beside one); a hard
  // link to one has its header too.
  for (const char* suffix : {"", "-wal", "-shm"}) {
    const std::string_view sv(suffix);
    if (!target_.ends_with(sv)) continue;
    const std::string db = target_.substr(0, target_.size() - sv.size());
    if (!db.empty() && is_sqlite_database(db))
      throw InputError(fmt::format(
          "{} is a SQLite database{}; cyclo never writes over one", sv.empty() ? path : db,
          sv.empty() ? "" : fmt::format(" ({} is its {} file)", path, sv.substr(1))));
  }
  // mkstemp: a name no one else uses (never a user's own PATH.tmp), in the target's
  // directory so that the rename is atomic.
  std::string tmp = target_ + ".XXXXXX";
  fd_ = mkstemp(tmp.data());
  if (fd_ < 0)
    throw InputError(fmt::format("{}: cannot write the file: {}", path, std::strerror(errno)));
  tmp_ = tmp;
  const mode_t mask = umask(0);
  umask(mask);
  // mkstemp creates it 0600; the file keeps the mode it had, or gets the one any new file gets.
  if (fchmod(fd_, exists ? st.st_mode & 07777 : 0666 & ~mask) != 0) error_ = errno;
}

OutputFile::~OutputFile() {
  if (fd_ >= 0 && fd_ != STDOUT_FILENO) ::close(fd_);
  std::error_code ec;
  if (!done_ && !tmp_.empty()) fs::remove(tmp_, ec);
}

void OutputFile::write(std::string_view text) {
  buffer_.append(text);
  if (buffer_.size() >= (size_t{1} << 16)) flush();
}

void OutputFile::flush() {
  if (!error_) {
    if (fd_ == STDOUT_FILENO && std::fflush(stdout) != 0) error_ = errno;
    if (!error_ && !write_all(fd_, buffer_)) error_ = errno;
  }
  buffer_.clear();
}

void OutputFile::close() {
  if (fd_ < 0) return;
  flush();
  if (fd_ == STDOUT_FILENO) {
    fd_ = -1;
    if (error_) {
      done_ = true;
      throw StdoutError(error_);
    }
    return;
  }
  if (::close(fd_) != 0 && !error_) error_ = errno;
  fd_ = -1;
  if (error_) fail(std::strerror(error_));
}

void OutputFile::commit() {
  close();
  done_ = true;
  std::error_code ec;
  if (!tmp_.empty()) fs::rename(tmp_, target_, ec);
  if (ec) fail(ec.message());
}

void OutputFile::fail(const std::string& why) {
  done_ = true;
  std::error_code ec;
  if (!tmp_.empty()) fs::remove(tmp_, ec);
  throw InputError(fmt::format("{}: cannot write the file: {}", path_, why));
}

void write_output(const std::string& path, std::string_view text) {
  OutputFile out(path);
  out.write(text);
  out.commit();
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
