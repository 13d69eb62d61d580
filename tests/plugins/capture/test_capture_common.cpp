// SPDX-License-Identifier: Apache-2.0
#include <gtest/gtest.h>

#include "capture/capture_common.hpp"
#include "capture_test_util.hpp"

namespace {

using namespace furrow::capture;
using capture_test::contains;

TEST(StampCsv, ReadsHeaderCommentsAndRows) {
  const auto d = capture_test::fresh_dir("stamps_ok");
  std::ofstream(d / "s.csv") << "index,stamp_ns\n# camera down\n\n0,100\n1, 200\n5,900\n";
  std::string error;
  const auto t = read_stamp_csv((d / "s.csv").string(), &error);
  ASSERT_TRUE(t) << error;
  ASSERT_EQ(t->size(), 3u);
  EXPECT_EQ(t->index[2], 5);
  EXPECT_EQ(t->stamp_ns[1], 200);
}

TEST(StampCsv, ErrorsNameFileAndLine) {
  const auto d = capture_test::fresh_dir("stamps_bad");
  std::string error;
  std::ofstream(d / "back.csv") << "0,100\n1,300\n2,250\n";
  EXPECT_FALSE(read_stamp_csv((d / "back.csv").string(), &error));
  EXPECT_TRUE(contains(error, "back.csv' line 3")) << error;
  EXPECT_TRUE(contains(error, "not increasing")) << error;
  std::ofstream(d / "equal.csv") << "0,100\n1,100\n";
  EXPECT_FALSE(read_stamp_csv((d / "equal.csv").string(), &error));
  EXPECT_TRUE(contains(error, "line 2")) << error;
  std::ofstream(d / "junk.csv") << "index,stamp\n0,100\n1,abc\n";
  EXPECT_FALSE(read_stamp_csv((d / "junk.csv").string(), &error));
  EXPECT_TRUE(contains(error, "junk.csv' line 3")) << error;
  std::ofstream(d / "idx.csv") << "0,100\n0,200\n";
  EXPECT_FALSE(read_stamp_csv((d / "idx.csv").string(), &error));
  EXPECT_TRUE(contains(error, "frame index")) << error;
  EXPECT_FALSE(read_stamp_csv((d / "missing.csv").string(), &error));
  EXPECT_TRUE(contains(error, "missing.csv")) << error;
}

TEST(FrameGapDetector, CountsFramesLostInGaps) {
  FrameGapDetector g(1.0 / 30.0);
  const std::int64_t p = 33'333'333;
  EXPECT_EQ(g.add(0), 0);
  EXPECT_EQ(g.add(p), 0);
  EXPECT_EQ(g.add(2 * p + p / 3), 0);  // jitter below 1.5 periods
  EXPECT_EQ(g.add(5 * p), 2);          // frames 3 and 4 lost
  EXPECT_EQ(g.add(6 * p), 0);
  FrameGapDetector none(0.0);  // unknown rate: never counts
  EXPECT_EQ(none.add(0), 0);
  EXPECT_EQ(none.add(1'000'000'000), 0);
}

TEST(ListImages, FolderAndGlobSorted) {
  const auto d = capture_test::fresh_dir("list");
  for (const char* n : {"b.png", "a.png", "c.jpg", "notes.txt"}) std::ofstream(d / n) << "x";
  const auto all = list_images(d.string());
  ASSERT_EQ(all.size(), 3u);
  EXPECT_TRUE(contains(all[0], "a.png"));
  EXPECT_EQ(list_images((d / "*.png").string()).size(), 2u);
  EXPECT_TRUE(list_images((d / "nope" / "*.png").string()).empty());
}

}  // namespace
