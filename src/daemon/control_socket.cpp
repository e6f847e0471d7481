#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "hida/core/error.hpp"
#include "hida/core/log.hpp"
#include "hida/daemon/daemon.hpp"

namespace hida::daemon {

namespace {
constexpr size_t kMaxLine = 4096;
constexpr int kClientTimeoutMs = 2000;

sockaddr_un socket_address(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.size() >= sizeof addr.sun_path) fail("%s: socket path too long", path.c_str());
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

// Reads until '\n', EOF, kMaxLine bytes or the deadline. Returns false on timeout/error.
bool read_line(int fd, std::string& line, int timeout_ms) {
  char buf[512];
  while (line.size() <= kMaxLine) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return !line.empty() || n == 0;
    line.append(buf, size_t(n));
    if (const auto nl = line.find('\n'); nl != std::string::npos) {
      line.resize(nl);
      return true;
    }
  }
  return true;  // over-long: the caller rejects it
}

void write_all(int fd, const std::string& text) {
  size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::send(fd, text.data() + off, text.size() - off, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    off += size_t(n);
  }
}

bool printable(const std::string& s) {
  for (unsigned char c : s)
    if ((c < 0x20 && c != '\t') || c == 0x7f) return false;
  return true;
}
}  // namespace

ControlServer::ControlServer(std::string path, Handler handler)
    : path_(std::move(path)), handler_(std::move(handler)) {
  const sockaddr_un addr = socket_address(path_);
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (listen_fd_ < 0) fail("control socket: %s", std::strerror(errno));
  ::unlink(path_.c_str());  // a stale socket from a previous run
  // Created 0660 from the start (umask), not chmod'ed afterwards: no window of wider access.
  const mode_t old_mask = ::umask(0117);
  const int rc = ::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  ::umask(old_mask);
  if (rc != 0 || ::listen(listen_fd_, 8) != 0) {
    const int e = errno;
    ::close(listen_fd_);
    fail("%s: cannot listen: %s", path_.c_str(), std::strerror(e));
  }
  if (::pipe2(wake_fd_, O_CLOEXEC) != 0) {
    ::close(listen_fd_);
    fail("control socket: pipe: %s", std::strerror(errno));
  }
  thread_ = std::thread([this] { serve(); });
}

ControlServer::~ControlServer() {
  const char x = 1;
  [[maybe_unused]] auto n = ::write(wake_fd_[1], &x, 1);
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  ::close(wake_fd_[0]);
  ::close(wake_fd_[1]);
  ::unlink(path_.c_str());
}

void ControlServer::serve() {
  for (;;) {
    pollfd fds[2] = {{listen_fd_, POLLIN, 0}, {wake_fd_[0], POLLIN, 0}};
    if (::poll(fds, 2, -1) < 0) {
      if (errno == EINTR) continue;
      log::error("control socket: poll: %s", std::strerror(errno));
      return;
    }
    if (fds[1].revents) return;
    if (!(fds[0].revents & POLLIN)) continue;
    const int client = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
    if (client < 0) continue;
    std::string line;
    std::string reply;
    if (!read_line(client, line, kClientTimeoutMs)) {
      reply = "error: no request within 2 s\n";
    } else {
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.size() > kMaxLine) reply = "error: request longer than 4096 bytes\n";
      else if (!printable(line)) reply = "error: request is not a line of text\n";
      else {
        try {
          reply = handler_(line);
        } catch (const std::exception& e) {
          reply = std::string("error: ") + e.what();
        }
        if (reply.empty() || reply.back() != '\n') reply += '\n';
      }
    }
    write_all(client, reply);
    ::close(client);
  }
}

std::string control_request(const std::string& socket_path, const std::string& line, double timeout_s) {
  const sockaddr_un addr = socket_address(socket_path);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) fail("socket: %s", std::strerror(errno));
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    fail("cannot reach hidad at %s: %s (is the service running?)", socket_path.c_str(), std::strerror(e));
  }
  write_all(fd, line + "\n");
  ::shutdown(fd, SHUT_WR);
  std::string reply;
  char buf[4096];
  const int timeout_ms = int(timeout_s * 1000);
  for (;;) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) {
      ::close(fd);
      fail("hidad did not answer within %.0f s", timeout_s);
    }
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    reply.append(buf, size_t(n));
  }
  ::close(fd);
  return reply;
}

}  // namespace hida::daemon
