// The benchmark's child processes: exit status, signals, CPU time and peak memory as wait4 reports them.
#include "services/benchmarking/child_process.hpp"

#include <csignal>
#include <fstream>

#include <gtest/gtest.h>

namespace modslam {
namespace {

const std::filesystem::path kLog = std::filesystem::temp_directory_path() / "modslam_child_process_test.log";

TEST(ChildProcess, ReportsTheExitStatusAndSendsOutputToTheLog) {
  ChildProcess child({"/bin/sh", "-c", "echo hello; echo oops >&2; exit 3"}, kLog);
  const ProcessUsage usage = child.wait();
  EXPECT_EQ(usage.exit_code, 3);
  std::ifstream log(kLog);
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  EXPECT_EQ(text, "hello\noops\n");
}

TEST(ChildProcess, MeasuresCpuTimeAndPeakMemoryOfTheChildAlone) {
  // About 0.3 s of CPU in a loop, and 200 MiB touched.
  ChildProcess child(
      {"/usr/bin/python3", "-c",
       "import time\nb = bytearray(200 * 1024 * 1024)\nfor i in range(0, len(b), 4096): b[i] = 1\n"
       "t = time.process_time()\nwhile time.process_time() - t < 0.3: pass\n"},
      kLog);
  const ProcessUsage usage = child.wait();
  ASSERT_EQ(usage.exit_code, 0);
  EXPECT_GT(usage.cpuSeconds(), 0.3);
  EXPECT_LT(usage.cpuSeconds(), 5.0);
  EXPECT_GT(usage.peak_rss_mib, 200);
  EXPECT_LT(usage.peak_rss_mib, 400);
  EXPECT_GE(usage.wall_seconds, usage.cpuSeconds() * 0.9);
}

TEST(ChildProcess, ASignalEndsItWith128PlusTheSignal) {
  ChildProcess child({"/bin/sleep", "30"}, kLog);
  EXPECT_FALSE(child.waitFor(0.05).has_value());
  child.signal(SIGINT);
  const auto usage = child.waitFor(10);
  ASSERT_TRUE(usage.has_value());
  EXPECT_EQ(usage->exit_code, 128 + SIGINT);
  EXPECT_LT(usage->wall_seconds, 10);
}

TEST(ChildProcess, AProgramThatCannotStartThrowsNamingIt) {
  try {
    ChildProcess child({"/nonexistent/modslam_tool"}, kLog);
    FAIL() << "expected an exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/modslam_tool"), std::string::npos);
  }
}

}  // namespace
}  // namespace modslam
