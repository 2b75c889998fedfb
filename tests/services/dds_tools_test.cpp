// The built modslam_play and modslam_echo as separate processes on a DDS domain of their own: frames cross
// the process boundary (shared memory), echo stops at --count with exit 0, and play, looping, stops
// cleanly on SIGINT with exit 0.
#include <array>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fcntl.h>
#include <spawn.h>
#include <string>
#include <sys/wait.h>
#include <vector>

#include <gtest/gtest.h>

#include "tests/support/dds_test_support.hpp"
#include "tests/support/synthetic_sequences.hpp"

extern char** environ;

namespace modslam {
namespace {

std::string tool(const char* name) {
  return std::string(MODSLAM_BINARY_DIR "/bin/") + name;
}

// Exit status of a process that has exited, -1 if it died from a signal.
int exitStatus(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Starts `arguments` (the program first) with its stdout discarded.
pid_t spawnQuietly(std::vector<std::string> arguments) {
  std::vector<char*> argv;
  for (auto& argument : arguments)
    argv.push_back(argument.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t quiet;
  posix_spawn_file_actions_init(&quiet);
  posix_spawn_file_actions_addopen(&quiet, STDOUT_FILENO, "/dev/null", O_WRONLY, 0);
  pid_t pid = 0;
  const int spawned = ::posix_spawn(&pid, argv[0], &quiet, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&quiet);
  return spawned == 0 ? pid : -1;
}

TEST(DdsTools, EchoPrintsWhatALoopingPlayPublishesAndPlayStopsOnSigint) {
  const auto dataset = testing::cachedSyntheticSequence("loop", 600, false, 1.0, 45);
  const std::string domain = std::to_string(testing::freshDomainId(20));
  // Frames are best effort: on a busy machine the first few after discovery can be lost, so the player
  // loops and echo stops at its count, rather than expecting one particular frame.
  const pid_t player = spawnQuietly({tool("modslam_play"), "--dataset", dataset.string(), "--loop",
                                     "--domain", domain, "--max-frames", "20", "--log-level", "error"});
  ASSERT_GT(player, 0);
  const std::string echo_command =
      tool("modslam_echo") + " rgbd_frames --count 10 --timeout 30 --domain " + domain + " 2>&1";
  FILE* echo = ::popen(echo_command.c_str(), "r");
  ASSERT_NE(echo, nullptr);
  std::vector<std::string> lines;
  std::array<char, 512> buffer{};
  while (std::fgets(buffer.data(), int(buffer.size()), echo))
    lines.emplace_back(buffer.data());
  EXPECT_EQ(exitStatus(::pclose(echo)), 0);

  const auto stop_asked = std::chrono::steady_clock::now();
  ASSERT_EQ(::kill(player, SIGINT), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(player, &status, 0), player);
  EXPECT_EQ(exitStatus(status), 0);
  EXPECT_LT(std::chrono::steady_clock::now() - stop_asked, std::chrono::seconds(3));

  ASSERT_EQ(lines.size(), 10u);
  long previous = -1;
  for (const auto& line : lines) {
    ASSERT_EQ(line.rfind("rgbd frame ", 0), 0u) << line;
    const long number = std::stol(line.substr(11));
    EXPECT_GT(number, previous) << line;
    EXPECT_NE(line.find("640x480 bgr8 + 16uc1"), std::string::npos) << line;
    previous = number;
  }
}

}  // namespace
}  // namespace modslam
