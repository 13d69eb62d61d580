// SPDX-License-Identifier: Apache-2.0
// furrow::OutputFile, the writer every sink uses: lines reach the disk while the file is open
// (without close or a flush call), only whole lines; the final name changes only at close, a
// failed run keeps its .partial and the earlier result; in replay a failed run's lines are cut
// back to the packets before the failing one, the same in every run and for any thread count.
#include "furrow/output_file.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "test_nodes.hpp"

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

class OutputFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("furrow_outfile_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(OutputFileTest, LinesReachTheDiskWhileOpenAndTheFinalNameOnlyAtClose) {
  const fs::path path = dir_ / "sub" / "out.csv";
  fs::create_directories(path.parent_path());
  std::ofstream(path) << "old\n";
  furrow::OutputFile f;
  ASSERT_TRUE(f.open(path).is_ok());
  EXPECT_EQ(f.write_path(), fs::path(path.string() + ".partial"));
  for (int i = 0; i < 3; ++i) f.write_line("line " + std::to_string(i));
  // The background flusher writes them out without a flush call (guarded wait, not a timing).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (slurp(f.write_path()) != "line 0\nline 1\nline 2\n" &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(slurp(f.write_path()), "line 0\nline 1\nline 2\n");
  EXPECT_EQ(slurp(path), "old\n") << "the final name changed before close";
  ASSERT_TRUE(f.close().is_ok());
  EXPECT_EQ(slurp(path), "line 0\nline 1\nline 2\n");
  EXPECT_FALSE(fs::exists(f.write_path()));
  EXPECT_EQ(f.lines(), 3);
  EXPECT_TRUE(f.close().is_ok()) << "close is idempotent";
}

TEST_F(OutputFileTest, DestroyedWithoutCloseKeepsThePartialFile) {
  const fs::path path = dir_ / "out.csv";
  {
    furrow::OutputFile f;
    ASSERT_TRUE(f.open(path).is_ok());
    f.write_line("a");
  }
  EXPECT_FALSE(fs::exists(path));
  EXPECT_EQ(slurp(path.string() + ".partial"), "a\n");
}

TEST_F(OutputFileTest, UnwritablePlaceIsAnErrorNamingThePath) {
  furrow::OutputFile f;
  const auto st = f.open("/proc/furrow_no_such_dir/x.csv");
  ASSERT_TRUE(st.is_error());
  EXPECT_NE(st.message().find("/proc/furrow_no_such_dir/x.csv"), std::string::npos) << st.message();
  fs::create_directories(dir_ / "folder");
  EXPECT_TRUE(f.open(dir_ / "folder").is_error());
}

TEST_F(OutputFileTest, InPlaceFilesAreNotRenamed) {
  fs::create_directories(dir_);
  furrow::OutputFile f;
  ASSERT_TRUE(f.open_in_place(dir_ / "t.csv").is_ok());
  f.write_line("x");
  ASSERT_TRUE(f.close().is_ok());
  EXPECT_EQ(slurp(dir_ / "t.csv"), "x\n");
  EXPECT_FALSE(fs::exists(dir_ / "t.csv.partial"));
}

// ---- inside runs ------------------------------------------------------------------------------

furrow::NodeRegistry& registry() {
  static furrow::NodeRegistry* r = [] {
    auto* reg = new furrow::NodeRegistry;
    reg->load_library(fs::path(FURROW_TEST_PLUGIN_DIR) / "libfurrow_util.so");
    furrow::test::add_test_types(*reg);
    return reg;
  }();
  return *r;
}

// counter -> fail (at call 5) -> sink a; counter -> pass -> sink b on another branch, which runs
// ahead of the failing node. Both files hold exactly packets 0..4 every time, for every thread
// count: what reaches the outputs before a failure does not depend on timing.
TEST_F(OutputFileTest, ReplayFailureKeepsExactlyThePacketsBeforeTheFailingOne) {
  ASSERT_NE(registry().find("util.csv_sink"), nullptr);
  fs::create_directories(dir_);
  const fs::path a = dir_ / "a.csv", b = dir_ / "b.csv";
  const std::string yaml = "nodes:\n"
                           "  - id: src\n    type: util.counter\n    params: {count: 2000}\n"
                           "  - id: boom\n    type: t.fail\n    params: {at: 5, mode: error}\n"
                           "    inputs: {in: src.out}\n"
                           "  - id: sa\n    type: util.csv_sink\n    params: {path: " + a.string() +
                           "}\n    inputs: {in: boom.out}\n"
                           "  - id: p\n    type: util.pass\n    inputs: {in: src.out}\n"
                           "  - id: sb\n    type: util.csv_sink\n    params: {path: " + b.string() +
                           "}\n    inputs: {in: p.out}\n";
  const auto g =
      furrow::validate_graph(furrow::parse_graph_string(yaml, "fail.yaml", {}), registry());
  std::string first_a, first_b;
  for (int threads : {1, 2, 8}) {
    for (int rep = 0; rep < 5; ++rep) {
      std::ofstream(a) << "earlier\n";
      furrow::RunOptions o;
      o.threads = threads;
      const auto r = furrow::run_graph(g, o);
      ASSERT_TRUE(r.status.is_error());
      EXPECT_NE(r.status.message().find("node 'boom' (t.fail)"), std::string::npos);
      EXPECT_EQ(slurp(a), "earlier\n") << "a failed run replaced the earlier result";
      const std::string got_a = slurp(a.string() + ".partial");
      const std::string got_b = slurp(b.string() + ".partial");
      EXPECT_FALSE(fs::exists(b));
      std::string want = "stamp_ns,type,value\n";
      for (int i = 0; i < 5; ++i) {
        want += std::to_string(furrow::from_seconds(i / 30.0)) + ",Scalar," + std::to_string(i) + "\n";
      }
      EXPECT_EQ(got_a, want) << "threads " << threads;
      EXPECT_EQ(got_b, want) << "threads " << threads;
    }
  }
}

}  // namespace
