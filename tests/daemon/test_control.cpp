#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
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
  struct stat st{};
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
