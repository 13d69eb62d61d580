// SPDX-License-Identifier: Apache-2.0
// Plugin loader: tiny real plugins built by tests/framework/CMakeLists.txt into
// <build>/tests/plugins_fixture/<case>/.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "furrow/executor.hpp"
#include "furrow/graph.hpp"
#include "furrow/registry.hpp"
#include "furrow/version.hpp"
#include "test_nodes.hpp"

namespace fs = std::filesystem;
using furrow::test::Store;

namespace {

fs::path fixture(const std::string& rel) { return fs::path(FURROW_TEST_FIXTURE_DIR) / rel; }

std::string all_errors(const furrow::NodeRegistry& r) {
  std::string s;
  for (const auto& e : r.errors()) s += e.path + ": " + e.message + "\n";
  return s;
}

const char* kDoubleGraph = R"(
nodes:
  - id: src
    type: t.source
    params: {count: 5, key: loader_src}
  - id: dbl
    type: fixture.double
    params: {gain: 3}
    inputs: {in: src.out}
  - id: rec
    type: t.record
    params: {key: loader_rec}
    inputs: {a: dbl.out}
)";

TEST(Loader, GoodPluginLoadsAndItsNodeRuns) {
  Store::get().clear();
  furrow::NodeRegistry registry;
  furrow::test::add_test_types(registry);
  const fs::path lib = fixture("good/libfurrow_fixture_good.so");
  ASSERT_TRUE(fs::exists(lib)) << lib;
  ASSERT_TRUE(registry.load_library(lib)) << all_errors(registry);
  EXPECT_TRUE(registry.errors().empty()) << all_errors(registry);
  const furrow::RegisteredType* t = registry.find("fixture.double");
  ASSERT_NE(t, nullptr);
  EXPECT_EQ(t->plugin_path, lib.string());
  EXPECT_EQ(t->plugin_name, "fixture");
  EXPECT_NE(t->library, nullptr);
  ASSERT_EQ(t->info->contract.inputs.size(), 1u);
  EXPECT_EQ(t->info->contract.inputs[0].type, "Scalar");

  const auto graph = furrow::validate_graph(furrow::parse_graph_string(kDoubleGraph, "g"), registry);
  furrow::RunOptions options;
  options.threads = 2;
  const furrow::RunResult result = furrow::run_graph(graph, options);
  ASSERT_TRUE(result.status.is_ok()) << result.status.message();
  const auto rec = Store::get().records("loader_rec");
  ASSERT_EQ(rec.size(), 5u);
  for (std::size_t i = 0; i < rec.size(); ++i) EXPECT_EQ(rec[i].value, 3.0 * static_cast<double>(i));
}

TEST(Loader, LibraryWithoutEntryPointIsRefused) {
  furrow::NodeRegistry registry;
  const fs::path lib = fixture("no_entry/libfixture_no_entry.so");
  ASSERT_TRUE(fs::exists(lib)) << lib;
  EXPECT_FALSE(registry.load_library(lib));
  ASSERT_EQ(registry.errors().size(), 1u);
  EXPECT_EQ(registry.errors()[0].path, lib.string());
  EXPECT_NE(registry.errors()[0].message.find("no entry point"), std::string::npos)
      << registry.errors()[0].message;
  EXPECT_NE(registry.errors()[0].message.find("furrow_plugin_entry"), std::string::npos);
  EXPECT_TRUE(registry.types().empty());
}

TEST(Loader, OtherAbiMajorIsRefused) {
  furrow::NodeRegistry registry;
  const fs::path lib = fixture("abi_major/libfurrow_fixture_abi_major.so");
  ASSERT_TRUE(fs::exists(lib)) << lib;
  EXPECT_FALSE(registry.load_library(lib));
  ASSERT_EQ(registry.errors().size(), 1u);
  const std::string& m = registry.errors()[0].message;
  EXPECT_NE(m.find("ABI 99."), std::string::npos) << m;
  EXPECT_NE(m.find("incompatible"), std::string::npos) << m;
  EXPECT_NE(m.find("ABI " + std::to_string(furrow::kAbiMajor) + "."), std::string::npos) << m;
  EXPECT_EQ(registry.find("fixture.double"), nullptr);
}

TEST(Loader, NewerAbiMinorIsRefused) {
  furrow::NodeRegistry registry;
  const fs::path lib = fixture("abi_minor/libfurrow_fixture_abi_minor.so");
  ASSERT_TRUE(fs::exists(lib)) << lib;
  EXPECT_FALSE(registry.load_library(lib));
  ASSERT_EQ(registry.errors().size(), 1u);
  const std::string& m = registry.errors()[0].message;
  EXPECT_NE(m.find("newer ABI"), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(furrow::kAbiMajor) + ".7"), std::string::npos) << m;
  EXPECT_EQ(registry.find("fixture.double"), nullptr);
}

TEST(Loader, NonElfFileIsRefusedAndDoesNotHideOthers) {
  furrow::NodeRegistry registry;
  registry.load_directory(fixture("junk"));
  ASSERT_EQ(registry.errors().size(), 1u) << all_errors(registry);
  EXPECT_EQ(fs::path(registry.errors()[0].path).filename(), "libjunk.so");
  EXPECT_NE(registry.errors()[0].message.find("not an ELF"), std::string::npos)
      << registry.errors()[0].message;
  // One broken file must not stop the next folder from loading.
  registry.load_directory(fixture("good"));
  EXPECT_NE(registry.find("fixture.double"), nullptr);
  EXPECT_EQ(registry.errors().size(), 1u) << all_errors(registry);
  ASSERT_EQ(registry.searched_dirs().size(), 2u);
}

TEST(Loader, MissingFileIsAnErrorNotACrash) {
  furrow::NodeRegistry registry;
  EXPECT_FALSE(registry.load_library(fixture("good/does_not_exist.so")));
  ASSERT_EQ(registry.errors().size(), 1u);
  EXPECT_NE(registry.errors()[0].message.find("not a file"), std::string::npos);
  registry.load_directory(fixture("no_such_folder"));  // silently nothing
  EXPECT_EQ(registry.errors().size(), 1u);
}

TEST(Loader, DuplicateTypeNameIsRecordedAndRefusedByValidation) {
  furrow::NodeRegistry registry;
  furrow::test::add_test_types(registry);
  registry.load_directory(fixture("dup"));
  const std::string a = fixture("dup/libfurrow_fixture_dup_a.so").string();
  const std::string b = fixture("dup/libfurrow_fixture_dup_b.so").string();
  ASSERT_EQ(registry.errors().size(), 1u) << all_errors(registry);
  EXPECT_EQ(registry.errors()[0].path, b);  // sorted load order: a first
  EXPECT_NE(registry.errors()[0].message.find("already registered by " + a), std::string::npos)
      << registry.errors()[0].message;
  const furrow::RegisteredType* t = registry.find("fixture.dup");
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->also_found_in.size(), 1u);

  const std::string yaml = R"(nodes:
  - id: src
    type: t.source
  - id: d
    type: fixture.dup
    inputs: {in: src.out}
)";
  try {
    furrow::validate_graph(furrow::parse_graph_string(yaml, "dup.yaml"), registry);
    FAIL() << "a graph using a type registered twice must be refused";
  } catch (const furrow::GraphError& e) {
    ASSERT_EQ(e.diagnostics().size(), 1u) << e.what();
    const std::string& m = e.diagnostics()[0].message;
    EXPECT_NE(m.find("more than one plugin"), std::string::npos) << m;
    EXPECT_NE(m.find(a), std::string::npos) << m;
    EXPECT_NE(m.find(b), std::string::npos) << m;
    EXPECT_EQ(e.diagnostics()[0].where.line, 5);
  }
}

TEST(Loader, InProcessDuplicateIsRecorded) {
  furrow::NodeRegistry registry;
  registry.add(furrow::make_node_type<furrow::test::Recorder>("t.same"), "first");
  registry.add(furrow::make_node_type<furrow::test::Recorder>("t.same"), "second");
  ASSERT_EQ(registry.errors().size(), 1u);
  EXPECT_EQ(registry.errors()[0].path, "second");
  ASSERT_NE(registry.find("t.same"), nullptr);
  EXPECT_EQ(registry.find("t.same")->also_found_in, std::vector<std::string>{"second"});
}

// A node instance created from a plugin stays usable after the registry is gone as long as the
// library reference (RegisteredType::library) is held, which is what the executor does.
TEST(Loader, NodeOutlivesRegistryWhileLibraryIsHeld) {
  const fs::path lib = fixture("good/libfurrow_fixture_good.so");
  std::shared_ptr<void> library;
  std::unique_ptr<furrow::Node> node;
  const furrow::NodeTypeInfo* info = nullptr;
  std::shared_ptr<void> params;
  {
    furrow::NodeRegistry registry;
    ASSERT_TRUE(registry.load_library(lib)) << all_errors(registry);
    const furrow::RegisteredType* t = registry.find("fixture.double");
    ASSERT_NE(t, nullptr);
    library = t->library;
    info = t->info;
    params = info->make_params();
    node = info->create(params.get());
  }
  void* h = dlopen(lib.c_str(), RTLD_NOW | RTLD_NOLOAD);
  EXPECT_NE(h, nullptr) << "the library was unloaded while a reference to it was held";
  if (h) dlclose(h);

  std::vector<furrow::OutputSet::Emission> out;
  furrow::Packet in = furrow::Packet::make(7, furrow::msg::Scalar{21.0});
  furrow::InputSet is(info->contract, &in, 7);
  furrow::OutputSet os(info->contract, out);
  ASSERT_TRUE(node->process(is, os).is_ok());
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0].packet.get<furrow::msg::Scalar>().value, 42.0);
  // Everything the plugin made (its packets' control blocks, the node, the params) goes before
  // the last library reference: after that its code may be unmapped.
  out.clear();
  node.reset();
  params.reset();
  library.reset();
}

// The same through the public API a caller is likely to use: a ValidatedGraph (holding node
// params made by the plugin, and pointers to registry entries) that outlives its registry.
// Runs in a child process: a crash there fails this test instead of the whole binary.
TEST(LoaderDeathTest, ValidatedGraphOutlivingRegistryDoesNotCrash) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        Store::get().clear();
        std::unique_ptr<furrow::ValidatedGraph> graph;
        {
          furrow::NodeRegistry registry;
          furrow::test::add_test_types(registry);
          if (!registry.load_library(fixture("good/libfurrow_fixture_good.so"))) std::exit(3);
          graph = std::make_unique<furrow::ValidatedGraph>(
              furrow::validate_graph(furrow::parse_graph_string(kDoubleGraph, "g"), registry));
        }
        furrow::RunOptions options;
        options.threads = 1;
        const furrow::RunResult r = furrow::run_graph(*graph, options);
        graph.reset();
        std::exit(r.status.is_ok() && Store::get().records("loader_rec").size() == 5 ? 0 : 4);
      },
      ::testing::ExitedWithCode(0), "");
}

}  // namespace
