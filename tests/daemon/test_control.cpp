#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <poll.h>
#include <thread>
#include <vector>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include "hida/core/error.hpp"
#include "hida/daemon/daemon.hpp"

namespace fs = std::filesystem;
using namespace hida::daemon;

static std::string socket_path(const std::string& name) {
  fs::create_directories(HIDA_TEST_TMP);
  return std::string(HIDA_TEST_TMP) + "/" + name + ".sock";
}

TEST(ControlServer, AnswersEachRequestLine) {
  ControlServer server(socket_path("echo"), [](const std::string& l) { return "ok: " + l; });
  EXPECT_EQ(control_request(server.path(), "status"), "ok: status\n");
  EXPECT_EQ(control_request(server.path(), "say find a chair"), "ok: say find a chair\n");
}

TEST(ControlServer, SocketIsForTheServiceUserAndGroupOnly) {
  ControlServer server(socket_path("perm"), [](const std::string&) { return "ok"; });
  struct stat st {};
  ASSERT_EQ(::stat(server.path().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0660u);
}

TEST(ControlServer, GarbageGetsAnErrorLineAndTheServerLivesOn) {
  ControlServer server(socket_path("garbage"), [](const std::string& l) -> std::string {
    if (l == "boom") throw hida::Error("handler failed");
    return "ok";
  });
  EXPECT_EQ(control_request(server.path(), std::string("\x01\x02\xff", 3)).rfind("error:", 0), 0u);
  EXPECT_EQ(control_request(server.path(), std::string(10000, 'a')).rfind("error:", 0), 0u);
  EXPECT_EQ(control_request(server.path(), "boom"), "error: handler failed\n");
  EXPECT_EQ(control_request(server.path(), "fine"), "ok\n");
}

TEST(ControlServer, AStalledClientIsDroppedAndOthersAreServed) {
  ControlServer server(socket_path("stall"), [](const std::string&) { return "ok"; });
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, server.path().c_str());
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  // Says nothing; the next client still gets its answer (after at most the 2 s client timeout).
  EXPECT_EQ(control_request(server.path(), "status", 5.0), "ok\n");
  ::close(fd);
}

static int connect_to(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, path.c_str());
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

TEST(ControlServer, TricklingAndIdleClientsDelayNoOtherClient) {
  ControlServer server(socket_path("trickle"), [](const std::string&) { return "ok"; });
  // Twenty connections that say nothing, and one that sends a byte every 0.4 s, never a newline:
  // each of them once held the server for its whole 2 s (the trickler's restarting on every byte).
  std::vector<int> idle;
  for (int i = 0; i < 20; ++i) idle.push_back(connect_to(server.path()));
  const int trickler = connect_to(server.path());
  ASSERT_GE(trickler, 0);
  std::atomic<bool> stop{false};
  std::thread trickle([&] {
    for (int i = 0; i < 10 && !stop; ++i) {
      // The server drops the trickler at 2 s while this loop still runs: a plain write() to the
      // closed socket would raise SIGPIPE and kill the test binary.
      [[maybe_unused]] auto n = ::send(trickler, "s", 1, MSG_NOSIGNAL);
      std::this_thread::sleep_for(std::chrono::milliseconds(400));
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  double worst_s = 0;
  for (int i = 0; i < 5; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    EXPECT_EQ(control_request(server.path(), "status", 5.0), "ok\n");
    worst_s = std::max(
        worst_s, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  EXPECT_LT(worst_s, 1.0);
  // The trickler's whole request had 2 s: it is dropped, with an error, while it still trickles.
  char buf[128];
  pollfd p{trickler, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 3000), 1);
  const ssize_t n = ::read(trickler, buf, sizeof buf);
  ASSERT_GT(n, 0);
  EXPECT_EQ(std::string(buf, size_t(n)).rfind("error: no complete request within 2 s", 0), 0u);
  stop = true;
  trickle.join();
  ::close(trickler);
  for (int fd : idle) ::close(fd);
}

TEST(ControlServer, ARegularFileAtTheSocketPathIsNotReplaced) {
  const std::string path = socket_path("plain-file");
  fs::remove(path);
  { std::ofstream(path) << "precious"; }
  try {
    ControlServer server(path, [](const std::string&) { return "ok"; });
    FAIL() << "the file was replaced by a socket";
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("exists and is not a socket"), std::string::npos)
        << e.what();
  }
  std::ifstream in(path);
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "precious");
}

TEST(ControlServer, ASecondServerDoesNotTakeALiveSocket) {
  ControlServer first(socket_path("taken"), [](const std::string&) { return "first"; });
  try {
    ControlServer second(first.path(), [](const std::string&) { return "second"; });
    FAIL() << "the second server took the socket";
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("another hidad is listening"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(control_request(first.path(), "status"), "first\n");
}

TEST(ControlServer, AStaleSocketIsReplaced) {
  const std::string path = socket_path("stale");
  {
    ControlServer old(path, [](const std::string&) { return "old"; });
  }
  // A socket left by a process that died without removing it.
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::close(fd);
  ControlServer server(path, [](const std::string&) { return "new"; });
  EXPECT_EQ(control_request(path, "status"), "new\n");
}

TEST(ControlServer, NoDaemonIsAClearError) {
  try {
    control_request(socket_path("absent"), "status");
    FAIL();
  } catch (const hida::Error& e) {
    EXPECT_NE(std::string(e.what()).find("is the service running"), std::string::npos);
  }
}

TEST(Notify, ReadyAndWatchdogReachTheNotifySocket) {
  const std::string path = socket_path("notify");
  ::unlink(path.c_str());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strcpy(addr.sun_path, path.c_str());
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  notify_ready();
  notify_watchdog();
  ::unsetenv("NOTIFY_SOCKET");
  char buf[256];
  ssize_t n = ::recv(fd, buf, sizeof buf, 0);
  EXPECT_EQ(std::string(buf, size_t(n)), "READY=1");
  n = ::recv(fd, buf, sizeof buf, 0);
  EXPECT_EQ(std::string(buf, size_t(n)), "WATCHDOG=1");
  ::close(fd);
}

TEST(ControlServer, AWatcherGetsThePublishedLinesInOrder) {
  ControlServer server(socket_path("watch"), [](const std::string&) { return "ok"; });
  std::mutex m;
  std::condition_variable cv;
  std::vector<std::string> got;
  std::thread watcher([&] {
    control_watch(server.path(), [&](const std::string& l) {
      std::lock_guard lock(m);
      got.push_back(l);
      cv.notify_all();
      return got.size() < 3;
    });
  });
  auto wait_for = [&](size_t n) {
    std::unique_lock lock(m);
    return cv.wait_for(lock, std::chrono::seconds(5), [&] { return got.size() >= n; });
  };
  ASSERT_TRUE(wait_for(1));  // registered: what is published from now on reaches it
  server.publish(R"({"event":"state","state":"scanning"})");
  server.publish(R"({"event":"say","text":"Half way."})");
  ASSERT_TRUE(wait_for(3));
  watcher.join();
  EXPECT_EQ(got,
            (std::vector<std::string>{"ok: watching", R"({"event":"state","state":"scanning"})",
                                      R"({"event":"say","text":"Half way."})"}));
  // Requests are still answered beside watchers.
  EXPECT_EQ(control_request(server.path(), "status", 5.0), "ok\n");
}

TEST(ControlServer, AWatcherThatDoesNotReadIsDroppedAndDelaysNobody) {
  ControlServer server(socket_path("slow-watch"), [](const std::string&) { return "ok"; });
  const int slow = connect_to(server.path());
  ASSERT_GE(slow, 0);
  ASSERT_EQ(::send(slow, "watch\n", 6, MSG_NOSIGNAL), 6);
  char first[64];
  pollfd p{slow, POLLIN, 0};
  ASSERT_EQ(::poll(&p, 1, 3000), 1);
  ASSERT_GT(::read(slow, first, sizeof first), 0);  // "ok: watching"
  // Far more than a socket buffer holds, never read.
  const std::string big(4000, 'x');
  for (int i = 0; i < 2000; ++i) server.publish(big);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_EQ(control_request(server.path(), "status", 5.0), "ok\n");
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  // The server closed it: reading what was queued ends in EOF.
  char buf[65536];
  ssize_t n = 1;
  for (int reads = 0; n > 0 && reads < 100000; ++reads) {
    pollfd q{slow, POLLIN, 0};
    if (::poll(&q, 1, 3000) != 1) break;
    n = ::read(slow, buf, sizeof buf);
  }
  EXPECT_EQ(n, 0) << "the slow watcher was not dropped";
  ::close(slow);
}
