// Where outputs go and how they get there (OutputFiles): a regular file through a temporary
// file beside it renamed over it, a symbolic link through to its target, a character device or a
// named pipe written to in place, a descriptor of this process (stdout, /dev/stdout, /dev/fd/N)
// written to directly. Everything is resolved and checked before any work (resolve_output).
#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <sstream>

#include <fcntl.h>
#include <linux/magic.h>
#include <sys/stat.h>
#include <sys/vfs.h>
#include <unistd.h>

#include "ffit/kernel/error.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/stop.h"

namespace ffit {
namespace {

namespace fs = std::filesystem;

std::string reason(int e) { return std::strerror(e); }

// The kernel's own file systems: files there are kernel settings, not outputs.
const char* kernel_file_system(const std::string& folder) {
  struct statfs s {};
  if (::statfs(folder.c_str(), &s) != 0) return nullptr;
  switch (static_cast<unsigned long>(s.f_type)) {
    case PROC_SUPER_MAGIC:
      return "/proc";
    case SYSFS_MAGIC:
      return "/sys";
    case CGROUP_SUPER_MAGIC:
    case CGROUP2_SUPER_MAGIC:
      return "a cgroup file system";
    case DEBUGFS_MAGIC:
      return "debugfs";
    case TRACEFS_MAGIC:
      return "tracefs";
    case SECURITYFS_MAGIC:
      return "securityfs";
    case BPF_FS_MAGIC:
      return "bpffs";
    case PSTOREFS_MAGIC:
      return "pstore";
    case EFIVARFS_MAGIC:
      return "efivarfs";
    default:
      return nullptr;
  }
}

// A new temporary file in `folder` for the output named `name`: `NAME.tmp-PID-K` with NAME cut to
// 100 bytes (a name near the system's 255 stays within it), created exclusively (a name that is
// there, a planted link among them, is never opened). Returns the descriptor, or -1 with errno.
int create_temp(const std::string& folder, const std::string& name, std::string& temp) {
  static std::mt19937_64 random{std::random_device{}() ^ static_cast<std::uint64_t>(::getpid())};
  for (int attempt = 0; attempt < 100; ++attempt) {
    char tail[64];
    std::snprintf(tail, sizeof tail, ".tmp-%d-%06llx", static_cast<int>(::getpid()),
                  static_cast<unsigned long long>(random() & 0xffffff));
    temp = (fs::path(folder) / (name.substr(0, 100) + tail)).string();
    const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOCTTY, 0666);
    if (fd >= 0 || errno != EEXIST) return fd;
  }
  errno = EEXIST;
  return -1;
}

// Writes all of `data` to `fd`; false with errno on a failure, and with EINTR when a stop was
// asked (a write blocked on a pipe whose reader does not read gives way to the signal).
bool write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    if (stop_requested()) {
      errno = EINTR;
      return false;
    }
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

// A stream buffer on a descriptor that keeps the errno of its first failed write.
class FdBuffer : public std::streambuf {
 public:
  explicit FdBuffer(int fd) : fd_(fd) { setp(buffer_, buffer_ + sizeof buffer_); }
  int error() const { return error_; }

 protected:
  int_type overflow(int_type c) override {
    if (!drain()) return traits_type::eof();
    if (!traits_type::eq_int_type(c, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(c);
      pbump(1);
    }
    return traits_type::not_eof(c);
  }
  int sync() override { return drain() ? 0 : -1; }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (n < static_cast<std::streamsize>(sizeof buffer_)) return std::streambuf::xsputn(s, n);
    if (!drain() || !put(s, static_cast<std::size_t>(n))) return 0;
    return n;
  }

 private:
  bool put(const char* s, std::size_t n) {
    if (error_ != 0) return false;
    if (!write_all(fd_, s, n)) {
      error_ = errno;
      return false;
    }
    return true;
  }
  bool drain() {
    const std::size_t n = static_cast<std::size_t>(pptr() - pbase());
    setp(buffer_, buffer_ + sizeof buffer_);
    return n == 0 || put(buffer_, n);
  }
  int fd_;
  int error_ = 0;
  char buffer_[1 << 16];
};

bool is_descriptor_folder(const std::string& folder) {
  // /proc/PID/fd or /proc/PID/task/TID/fd of this process (/proc/self resolves to /proc/PID)
  const std::string own = "/proc/" + std::to_string(::getpid()) + "/";
  if (folder.rfind(own, 0) != 0) return false;
  const std::string rest = folder.substr(own.size());
  if (rest == "fd") return true;
  return rest.rfind("task/", 0) == 0 && rest.size() > 8 && rest.compare(rest.size() - 3, 3, "/fd") == 0;
}

} // namespace

std::string file_identity(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {};
  return "inode:" + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
}

bool is_stream(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && (S_ISFIFO(st.st_mode) || S_ISCHR(st.st_mode));
}

OutputTarget resolve_output(const std::string& given, const std::string& label) {
  std::string quoted = label + " '" + given + "'";
  OutputTarget t;
  t.given = given;
  const auto descriptor = [&](int fd) {
    const int flags = ::fcntl(fd, F_GETFL);
    if (flags < 0)
      throw InvalidArgument(quoted + ": " +
                            (fd == 1 ? std::string("standard output") : "descriptor " + std::to_string(fd)) +
                            " is not open");
    if ((flags & O_ACCMODE) == O_RDONLY)
      throw InvalidArgument(quoted + ": " +
                            (fd == 1 ? std::string("standard output") : "descriptor " + std::to_string(fd)) +
                            " is not open for writing");
    t.kind = OutputTarget::Kind::stream;
    t.fd = fd;
    t.path = fd == 1 ? "stdout" : fd == 2 ? "stderr" : given;
    t.identity = "fd:" + std::to_string(fd);
    return t;
  };
  if (given == "-") return descriptor(1);
  if (given.empty()) throw InvalidArgument(label + ": an empty file name");
  std::string path = given;
  for (int hop = 0;; ++hop) {
    if (hop > 40) throw InvalidArgument(quoted + ": a loop of symbolic links");
    const fs::path p(path);
    const std::string name = p.filename().string();
    const std::string folder_text = p.parent_path().empty() ? "." : p.parent_path().string();
    if (name.empty() || name == "." || name == "..") {
      std::error_code ec;
      if (fs::is_directory(path, ec)) throw InvalidArgument(quoted + " is a folder");
      throw InvalidArgument(quoted + " names a folder (it ends in '" + (name.empty() ? "/" : name) + "'), not a file");
    }
    std::error_code ec;
    const fs::path real = fs::canonical(folder_text, ec);
    if (ec) {
      const int e = ec.value();
      if (e == ENOENT) throw InvalidArgument(quoted + ": its folder '" + folder_text + "' does not exist");
      if (e == ENOTDIR) throw InvalidArgument(quoted + ": its folder '" + folder_text + "' is not a folder");
      throw InvalidArgument(quoted + ": its folder '" + folder_text + "' cannot be reached (" + ec.message() + ")");
    }
    const std::string folder = real.string();
    if (!fs::is_directory(real, ec))
      throw InvalidArgument(quoted + ": its folder '" + folder_text + "' is not a folder");
    const bool digits = name.find_first_not_of("0123456789") == std::string::npos && name.size() < 9;
    if (digits && is_descriptor_folder(folder)) return descriptor(std::stoi(name)); // /dev/stdout, /dev/fd/N
    const std::string full = (real / name).string();
    struct stat st {};
    bool exists = false;
    if (::lstat(full.c_str(), &st) == 0) {
      if (S_ISLNK(st.st_mode)) { // written through: the link stays, its target is what is written
        std::vector<char> target(PATH_MAX + 1);
        const ssize_t n = ::readlink(full.c_str(), target.data(), target.size() - 1);
        if (n < 0) throw InvalidArgument(quoted + ": its link cannot be read (" + reason(errno) + ")");
        const std::string to(target.data(), static_cast<std::size_t>(n));
        path = (!to.empty() && to[0] == '/') ? to : (real / to).string();
        quoted = label + " '" + given + "' (a symbolic link to '" + path + "')";
        continue;
      }
      if (S_ISDIR(st.st_mode)) throw InvalidArgument(quoted + " is a folder");
      if (S_ISSOCK(st.st_mode))
        throw InvalidArgument(quoted + " is a socket; ffit writes to files, character devices and named pipes");
      if (S_ISBLK(st.st_mode))
        throw InvalidArgument(quoted + " is a block device (a disk or a partition); ffit does not write onto disks");
      if (S_ISCHR(st.st_mode) || S_ISFIFO(st.st_mode)) {
        t.kind = OutputTarget::Kind::device;
        t.path = full;
        t.identity =
            (S_ISCHR(st.st_mode) ? "chr:" : "inode:") + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
        t.shareable = S_ISCHR(st.st_mode);
        if (::access(full.c_str(), W_OK) != 0)
          throw InvalidArgument(quoted + ": cannot be written (" + reason(errno) + ")");
        return t;
      }
      if (st.st_nlink > 1) { // replaced, its other names would keep the old content
        if (::access(full.c_str(), W_OK) != 0)
          throw InvalidArgument(quoted + ": cannot be written (" + reason(errno) + ")");
        t.kind = OutputTarget::Kind::linked;
        t.path = full;
        t.identity = "inode:" + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino);
        return t;
      }
      // the rename at the end must be able to replace it: not an immutable or append-only file
      // (opened for writing, not truncated: EPERM; a read-only file of one's own is replaced, as
      // its folder allows), nor another user's in a sticky folder (/tmp)
      const int probe = ::open(full.c_str(), O_WRONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
      if (probe >= 0)
        ::close(probe);
      else if (errno == EPERM)
        throw InvalidArgument(quoted + ": cannot be replaced (it is immutable or append-only: chattr +i or +a)");
      struct stat dir {};
      const uid_t me = ::geteuid();
      if (me != 0 && ::stat(folder.c_str(), &dir) == 0 && (dir.st_mode & S_ISVTX) && st.st_uid != me &&
          dir.st_uid != me)
        throw InvalidArgument(quoted + ": belongs to another user in the sticky folder '" + folder_text +
                              "', where it cannot be replaced");
      exists = true;
    } else if (errno != ENOENT) {
      throw InvalidArgument(quoted + ": cannot be written (" + reason(errno) + ")");
    }
    // a regular file, new or to be replaced: its folder must take a new file of that name
    if (const char* kernel = kernel_file_system(folder))
      throw InvalidArgument(quoted + ": its folder '" + folder_text + "' is on " + kernel +
                            ", a kernel file system, not storage for files");
    const long name_max = ::pathconf(folder.c_str(), _PC_NAME_MAX);
    if (name_max > 0 && name.size() > static_cast<std::size_t>(name_max))
      throw InvalidArgument(quoted + ": its name is " + std::to_string(name.size()) + " bytes long, more than the " +
                            std::to_string(name_max) + " its folder's file system takes");
    std::string temp;
    const int fd = create_temp(folder, name, temp);
    if (fd < 0) {
      const int e = errno;
      if (e == EACCES || e == EPERM)
        throw InvalidArgument(quoted + ": its folder '" + folder_text + "' is not writable");
      if (e == EROFS)
        throw InvalidArgument(quoted + ": its folder '" + folder_text + "' is on a read-only file system");
      throw InvalidArgument(quoted + ": cannot be written in its folder '" + folder_text + "' (" + reason(e) + ")");
    }
    ::close(fd);
    ::unlink(temp.c_str());
    t.kind = OutputTarget::Kind::file;
    t.path = full;
    t.identity = exists ? "inode:" + std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino) : "path:" + full;
    return t;
  }
}

struct OutputFiles::Impl {
  struct File {
    OutputTarget target;
    std::string temp; // file: the temporary file
    int fd = -1;      // file: the temporary file's descriptor; device: opened at commit
    std::unique_ptr<FdBuffer> buffer;
    std::ostringstream memory; // stream and device: the bytes, written at commit
    std::unique_ptr<std::ostream> out;
  };
  std::vector<std::unique_ptr<File>> files;
  bool done = false;

  void discard() {
    for (auto& f : files) {
      if (f->fd >= 0) ::close(f->fd), f->fd = -1;
      if (!f->temp.empty()) ::unlink(f->temp.c_str()), f->temp.clear();
    }
  }
};

OutputFiles::OutputFiles() : impl_(std::make_unique<Impl>()) {}

OutputFiles::~OutputFiles() {
  if (!impl_->done) impl_->discard();
}

std::ostream& OutputFiles::add(const std::string& path) {
  auto f = std::make_unique<Impl::File>();
  try {
    f->target = resolve_output(path, "output");
  } catch (const InvalidArgument& e) {
    throw IOError(e.what());
  }
  if (f->target.kind == OutputTarget::Kind::file) {
    const fs::path target(f->target.path);
    f->fd = create_temp(target.parent_path().string(), target.filename().string(), f->temp);
    if (f->fd < 0) throw IOError(path + ": cannot be written (" + reason(errno) + ")");
    struct stat st {};
    if (::stat(f->target.path.c_str(), &st) == 0 && S_ISREG(st.st_mode))
      ::fchmod(f->fd, st.st_mode & 07777); // a replaced file keeps its mode
    f->buffer = std::make_unique<FdBuffer>(f->fd);
    f->out = std::make_unique<std::ostream>(f->buffer.get());
  } else {
    f->out = std::make_unique<std::ostream>(f->memory.rdbuf());
  }
  impl_->files.push_back(std::move(f));
  return *impl_->files.back()->out;
}

void OutputFiles::commit() {
  auto& files = impl_->files;
  const auto fail = [&](const Impl::File& f, int e) {
    const std::string name = f.target.given == "-" ? "stdout" : f.target.given;
    impl_->discard();
    impl_->done = true;
    if (stop_requested()) throw Interrupted(); // a write cut short by a stop
    throw IOError(name + ": writing failed (" + reason(e) + ")");
  };
  for (auto& f : files) {
    if (f->target.kind != OutputTarget::Kind::file) continue;
    f->out->flush();
    if (f->buffer->error() != 0) fail(*f, f->buffer->error());
    if (!*f->out) fail(*f, EIO);
    const int fd = f->fd;
    f->fd = -1;
    if (::close(fd) != 0) fail(*f, errno);
  }
  // devices, named pipes and hard-linked files are opened now (a pipe waits for its reader, or
  // for a stop); a linked file is cut only once it is written
  const auto in_place = [](const Impl::File& f) {
    return f.target.kind == OutputTarget::Kind::device || f.target.kind == OutputTarget::Kind::linked;
  };
  for (auto& f : files) {
    if (!in_place(*f)) continue;
    for (;;) {
      f->fd = ::open(f->target.path.c_str(), O_WRONLY | O_CLOEXEC | O_NOCTTY);
      if (f->fd >= 0) break;
      const int e = errno;
      if (e == EINTR && !stop_requested()) continue;
      if (e == EINTR) break;
      fail(*f, e);
    }
  }
  if (stop_requested()) { // the last moment to stop: after it, the targets are written
    impl_->discard();
    impl_->done = true;
    throw Interrupted();
  }
  // written in place first: if one fails, no file has been replaced yet
  for (auto& f : files) {
    if (f->target.kind == OutputTarget::Kind::file) continue;
    const std::string bytes = f->memory.str();
    const int fd = f->target.kind == OutputTarget::Kind::stream ? f->target.fd : f->fd;
    if (f->target.kind == OutputTarget::Kind::linked && ::ftruncate(fd, 0) != 0) fail(*f, errno);
    if (!write_all(fd, bytes.data(), bytes.size())) fail(*f, errno);
    if (in_place(*f)) {
      const int own = f->fd;
      f->fd = -1;
      if (::close(own) != 0) fail(*f, errno);
    }
  }
  // then the replacements, all or none: each file there is kept under a second name (a hard link)
  // until every rename has gone; where one fails, those renamed before it get their old contents
  // back (or go, where they were new)
  struct Replaced {
    std::string target, backup;
    bool existed = false; // (a file that was there but could not be kept is left as it now is)
  };
  std::vector<Replaced> replaced;
  const auto restore = [&] {
    for (auto r = replaced.rbegin(); r != replaced.rend(); ++r) {
      if (!r->backup.empty()) {
        if (std::rename(r->backup.c_str(), r->target.c_str()) != 0)
          std::fprintf(stderr, "warning: %s: its earlier contents could not be restored (they are in %s)\n",
                       r->target.c_str(), r->backup.c_str());
      } else if (!r->existed) {
        ::unlink(r->target.c_str());
      }
    }
  };
  for (auto& f : files) {
    if (f->target.kind != OutputTarget::Kind::file) continue;
    std::string backup;
    struct stat st {};
    const bool existed = ::lstat(f->target.path.c_str(), &st) == 0;
    if (existed && S_ISREG(st.st_mode)) {
      const fs::path target(f->target.path);
      const int fd = create_temp(target.parent_path().string(), target.filename().string(), backup);
      if (fd >= 0) {
        ::close(fd);
        ::unlink(backup.c_str());
        if (::link(f->target.path.c_str(), backup.c_str()) != 0)
          backup.clear(); // (no backup: as before, it cannot be restored)
      } else {
        backup.clear();
      }
    }
    if (std::rename(f->temp.c_str(), f->target.path.c_str()) != 0) {
      const int e = errno;
      if (!backup.empty()) ::unlink(backup.c_str());
      restore();
      fail(*f, e);
    }
    f->temp.clear();
    replaced.push_back({f->target.path, backup, existed});
  }
  for (const Replaced& r : replaced)
    if (!r.backup.empty()) ::unlink(r.backup.c_str());
  impl_->done = true;
}

} // namespace ffit
