#include <algorithm>
#include <cerrno>
#include <chrono>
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
// A client has this long from connecting to sending its whole line, however it trickles.
constexpr auto kRequestDeadline = std::chrono::seconds(2);
// More open connections than this and a new one is answered "busy" at once and closed.
constexpr size_t kMaxClients = 64;
// The poll timeout when no client is waiting: the watchdog's heartbeat period.
constexpr int kIdleBeatMs = 500;
// Published lines not yet sent to the watchers; the oldest go beyond this.
constexpr size_t kMaxPublished = 256;

using Clock = std::chrono::steady_clock;

sockaddr_un socket_address(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty()) fail("control socket: the path is empty");
  if (path.size() >= sizeof addr.sun_path) fail("%s: socket path too long", path.c_str());
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

// Sends what the socket takes now; a client that does not read its reply loses the rest.
void send_now(int fd, const std::string& text) {
  size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::send(fd, text.data() + off, text.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return;
    off += size_t(n);
  }
}

// All of `text` or nothing more: false when the socket would block (its reader is behind).
bool send_whole(int fd, const std::string& text) {
  size_t off = 0;
  while (off < text.size()) {
    const ssize_t n = ::send(fd, text.data() + off, text.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    off += size_t(n);
  }
  return true;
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

// "client pid 1234 (uid 0)" for log lines about a client.
std::string peer_name(int fd) {
  ucred cred{};
  socklen_t len = sizeof cred;
  if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) != 0) return "unknown client";
  return strprintf("client pid %d (uid %u)", int(cred.pid), unsigned(cred.uid));
}

}  // namespace

bool check_socket_path(const std::string& path) {
  const sockaddr_un addr = socket_address(path);
  struct stat st {};
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return false;
    fail("%s: cannot inspect the socket path: %s", path.c_str(), std::strerror(errno));
  }
  if (!S_ISSOCK(st.st_mode))
    fail("%s: exists and is not a socket; refusing to replace it", path.c_str());
  const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (probe < 0) fail("control socket: %s", std::strerror(errno));
  const bool live = ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) == 0;
  const int err = errno;
  ::close(probe);
  if (live)
    fail("%s: another hidad is listening on this socket; refusing to take it", path.c_str());
  if (err != ECONNREFUSED)
    fail("%s: cannot tell whether the socket is in use: %s", path.c_str(), std::strerror(err));
  return true;
}

ControlServer::ControlServer(std::string path, Handler handler)
    : path_(std::move(path)), handler_(std::move(handler)) {
  const sockaddr_un addr = socket_address(path_);
  if (check_socket_path(path_)) ::unlink(path_.c_str());  // a stale socket from a previous run
  listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (listen_fd_ < 0) fail("control socket: %s", std::strerror(errno));
  // Created 0660 from the start (umask), not chmod'ed afterwards: no window of wider access.
  const mode_t old_mask = ::umask(0117);
  const int rc = ::bind(listen_fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr);
  ::umask(old_mask);
  if (rc != 0 || ::listen(listen_fd_, 64) != 0) {
    const int e = errno;
    ::close(listen_fd_);
    fail("%s: cannot listen: %s", path_.c_str(), std::strerror(e));
  }
  if (::pipe2(wake_fd_, O_CLOEXEC) != 0 || ::pipe2(publish_fd_, O_CLOEXEC | O_NONBLOCK) != 0) {
    const int e = errno;
    for (int fd : {wake_fd_[0], wake_fd_[1]})
      if (fd >= 0) ::close(fd);
    ::close(listen_fd_);
    ::unlink(path_.c_str());
    fail("control socket: pipe: %s", std::strerror(e));
  }
  thread_ = std::thread([this] { serve(); });
}

ControlServer::~ControlServer() {
  const char x = 1;
  [[maybe_unused]] auto n = ::write(wake_fd_[1], &x, 1);
  if (thread_.joinable()) thread_.join();
  ::close(listen_fd_);
  for (int fd : {wake_fd_[0], wake_fd_[1], publish_fd_[0], publish_fd_[1]}) ::close(fd);
  ::unlink(path_.c_str());
}

void ControlServer::publish(const std::string& line) {
  {
    std::lock_guard lock(published_mutex_);
    if (published_.size() >= kMaxPublished) published_.pop_front();
    published_.push_back(line + "\n");
  }
  // A full pipe already holds a wake-up: the byte is not needed.
  const char x = 1;
  [[maybe_unused]] auto n = ::write(publish_fd_[1], &x, 1);
}

// One connection being served: what it sent so far and when its time is up.
struct ControlServer::Client {
  int fd = -1;
  std::string line;
  Clock::time_point deadline;
  bool done = false;      // a whole line, EOF or too long: answer it
  bool watching = false;  // asked "watch": gets the published lines, no deadline
};

// Returns false when accepting failed for want of descriptors or memory: the connection stays
// queued and the listening socket readable, so the caller pauses it rather than spin.
bool ControlServer::accept_clients(std::vector<Client>& clients) {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (fd < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR || errno == ECONNABORTED)
        return true;
      log::error("control socket: accept: %s; pausing new connections", std::strerror(errno));
      return false;
    }
    if (clients.size() >= kMaxClients) {
      log::warn("control socket: %s refused: %zu connections open already", peer_name(fd).c_str(),
                clients.size());
      send_now(fd, strprintf("error: busy (%zu connections open); try again\n", kMaxClients));
      ::close(fd);
      continue;
    }
    clients.push_back({fd, {}, Clock::now() + kRequestDeadline});
  }
}

// Reads what the client has sent; marks it done at '\n', EOF or more than kMaxLine bytes.
void ControlServer::read_client(Client& c) {
  char buf[512];
  for (;;) {
    const ssize_t n = ::read(c.fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      if (errno != EAGAIN && errno != EWOULDBLOCK) c.done = true;
      return;
    }
    if (n == 0) {
      c.done = true;
      return;
    }
    c.line.append(buf, size_t(n));
    if (const auto nl = c.line.find('\n'); nl != std::string::npos) {
      c.line.resize(nl);
      c.done = true;
      return;
    }
    if (c.line.size() > kMaxLine) {
      c.done = true;
      return;
    }
  }
}

std::string ControlServer::reply_to(std::string line) {
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.size() > kMaxLine) return "error: request longer than 4096 bytes\n";
  if (!printable(line)) return "error: request is not a line of text\n";
  std::string reply;
  try {
    reply = handler_(line);
  } catch (const std::exception& e) { reply = std::string("error: ") + e.what(); }
  if (reply.empty() || reply.back() != '\n') reply += '\n';
  return reply;
}

// Every waiting published line to every watcher; a watcher that cannot take one whole is dropped.
void ControlServer::send_published(std::vector<Client>& clients) {
  char drain[256];
  while (::read(publish_fd_[0], drain, sizeof drain) > 0) {}
  std::deque<std::string> lines;
  {
    std::lock_guard lock(published_mutex_);
    lines.swap(published_);
  }
  for (Client& c : clients) {
    if (!c.watching || c.fd < 0) continue;
    for (const std::string& l : lines)
      if (!send_whole(c.fd, l)) {
        log::warn("control socket: %s does not read what it watches; dropped",
                  peer_name(c.fd).c_str());
        ::close(c.fd);
        c.fd = -1;
        break;
      }
  }
}

// Clients are served side by side: one poll over the listening socket and every connection,
// each connection with its own whole-request deadline, so a client that trickles bytes or says
// nothing delays nobody else. Handlers run on this thread one at a time.
void ControlServer::serve() {
  std::vector<Client> clients;
  std::vector<pollfd> fds;
  Clock::time_point accept_paused_until{};
  for (;;) {
    beat_.beat();
    int timeout_ms = kIdleBeatMs;
    const auto now = Clock::now();
    const bool accepting = now >= accept_paused_until;
    if (!accepting) timeout_ms = 100;  // the pause is 100 ms: look again then
    for (const Client& c : clients)
      if (!c.watching)
        timeout_ms = std::min<int>(
            timeout_ms,
            int(std::max<int64_t>(
                0, std::chrono::duration_cast<std::chrono::milliseconds>(c.deadline - now).count() +
                       1)));
    fds.assign({{listen_fd_, short(accepting ? POLLIN : 0), 0},
                {wake_fd_[0], POLLIN, 0},
                {publish_fd_[0], POLLIN, 0}});
    for (const Client& c : clients) fds.push_back({c.fd, POLLIN, 0});
    if (::poll(fds.data(), nfds_t(fds.size()), timeout_ms) < 0) {
      if (errno == EINTR) continue;
      log::error("control socket: poll: %s", std::strerror(errno));
      break;
    }
    if (fds[1].revents) break;
    for (size_t k = 0; k < clients.size(); ++k)
      if (fds[k + 3].revents) read_client(clients[k]);
    for (Client& c : clients) {
      if (c.watching) {
        if (!c.done) continue;  // it hung up (or sent more): done with it
      } else if (c.done) {
        std::string line = c.line;
        if (!line.empty() && line.back() == '\r') line.pop_back();
        if (line == "watch") {
          c.watching = true;
          c.done = false;
          c.line.clear();
          send_now(c.fd, "ok: watching\n");
          continue;
        }
        send_now(c.fd, reply_to(c.line));
      } else if (Clock::now() >= c.deadline) {
        log::warn("control socket: %s sent no complete request within 2 s; dropped",
                  peer_name(c.fd).c_str());
        send_now(c.fd, "error: no complete request within 2 s\n");
      } else {
        continue;
      }
      ::close(c.fd);
      c.fd = -1;
    }
    if (fds[2].revents) send_published(clients);
    std::erase_if(clients, [](const Client& c) { return c.fd < 0; });
    if ((fds[0].revents & POLLIN) && !accept_clients(clients))
      accept_paused_until = Clock::now() + std::chrono::milliseconds(100);
  }
  for (const Client& c : clients) ::close(c.fd);
}

// A connected stream socket to the daemon at `socket_path`; throws hida::Error if it is not there.
static int connect_to_daemon(const std::string& socket_path) {
  const sockaddr_un addr = socket_address(socket_path);
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) fail("socket: %s", std::strerror(errno));
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    const int e = errno;
    ::close(fd);
    fail("cannot reach hidad at %s: %s (is the service running?)", socket_path.c_str(),
         std::strerror(e));
  }
  return fd;
}

void control_watch(const std::string& socket_path,
                   const std::function<bool(const std::string&)>& line) {
  const int fd = connect_to_daemon(socket_path);
  write_all(fd, "watch\n");
  std::string pending;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    pending.append(buf, size_t(n));
    for (size_t nl; (nl = pending.find('\n')) != std::string::npos;) {
      const std::string l = pending.substr(0, nl);
      pending.erase(0, nl + 1);
      if (!line(l)) {
        ::close(fd);
        return;
      }
    }
  }
  ::close(fd);
}

std::string control_request(const std::string& socket_path, const std::string& line,
                            double timeout_s) {
  const int fd = connect_to_daemon(socket_path);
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
