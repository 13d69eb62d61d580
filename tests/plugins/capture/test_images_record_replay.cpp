// SPDX-License-Identifier: Apache-2.0
// The chain a user runs to turn a folder of camera images into a replayable dataset:
// capture.images -> io.record -> (dataset folder) -> capture.dataset, through real graphs and the
// real plugins. Pixels and stamps must come back exactly (lossless PNG, exact int64 stamps): the
// recording is replayed and recorded again, and the second recording equals the source images.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"

namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("furrow_cap_rt_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

furrow::RunResult run(const std::string& yaml, const furrow::NodeRegistry& registry) {
  const auto graph = furrow::validate_graph(furrow::parse_graph_string(yaml, "roundtrip"), registry);
  return furrow::run_graph(graph, furrow::RunOptions{});
}

TEST(CaptureRoundTrip, ImagesToRecordToDatasetIsExact) {
  furrow::NodeRegistry registry;
  registry.load_default_path();
  for (const char* t : {"capture.images", "io.record", "capture.dataset", "io.tum_sink"}) {
    if (!registry.find(t)) GTEST_SKIP() << t << " not built (plugins capture and io)";
  }
  const fs::path root = temp_dir("images");
  const fs::path frames = root / "frames";
  fs::create_directories(frames);
  std::mt19937 rng(5);
  std::vector<cv::Mat> truth;
  std::vector<std::int64_t> stamps;
  std::ofstream csv(root / "stamps.csv");
  csv << "index,stamp_ns\n";
  for (int i = 0; i < 7; ++i) {
    cv::Mat img(48, 64, CV_8UC1);
    cv::randu(img, 0, 256);
    char name[32];
    std::snprintf(name, sizeof name, "%04d.png", i);
    ASSERT_TRUE(cv::imwrite((frames / name).string(), img));
    truth.push_back(img);
    const std::int64_t stamp = 1'000'000'007LL + i * 33'333'333LL + (rng() % 1000);
    stamps.push_back(stamp);
    csv << i << "," << stamp << "\n";
  }
  csv.close();

  const fs::path dataset = root / "recorded";
  const furrow::RunResult rec = run(
      "nodes:\n"
      "  - {id: cam, type: capture.images, params: {path: '" + frames.string() +
          "', timestamps: '" + (root / "stamps.csv").string() + "', camera: down, color: grey}}\n"
      "  - {id: rec, type: io.record, params: {path: '" + dataset.string() +
          "'}, inputs: {down: cam.image}}\n",
      registry);
  ASSERT_TRUE(rec.status) << rec.status.message();
  ASSERT_TRUE(fs::exists(dataset / "dataset.yaml"));
  EXPECT_FALSE(fs::exists(dataset.string() + ".partial"));

  // Replay: capture.dataset -> io.record again; the second recording must equal the first.
  const fs::path again = root / "again";
  const furrow::RunResult rep = run(
      "nodes:\n"
      "  - {id: data, type: capture.dataset, params: {path: '" + dataset.string() +
          "', require: [down]}}\n"
      "  - {id: rec, type: io.record, params: {path: '" + again.string() +
          "'}, inputs: {down: data.down}}\n",
      registry);
  ASSERT_TRUE(rep.status) << rep.status.message();

  std::ifstream ts(again / "down" / "timestamps.csv");
  std::string line;
  std::getline(ts, line);  // header
  std::vector<std::int64_t> replayed;
  while (std::getline(ts, line)) {
    const auto comma = line.find(',');
    replayed.push_back(std::stoll(line.substr(comma + 1)));
  }
  EXPECT_EQ(replayed, stamps);
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(again / "down")) {
    if (e.path().extension() == ".png") pngs.push_back(e.path());
  }
  std::sort(pngs.begin(), pngs.end());
  ASSERT_EQ(pngs.size(), truth.size());
  for (std::size_t i = 0; i < pngs.size(); ++i) {
    const cv::Mat back = cv::imread(pngs[i].string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(back.type(), CV_8UC1) << pngs[i];
    EXPECT_EQ(cv::countNonZero(back != truth[i]), 0) << "frame " << i << " differs";
  }
  fs::remove_all(root);
}

}  // namespace
