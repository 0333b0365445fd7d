// calib-task's checkpoint file (fsw/app/checkpoint_store.hpp) and what the
// node does with a bad one: every refusal has its reason, and a refused or
// missing checkpoint is a cold start (docs/reliability.md "Warm restart").
// The resumes themselves are tested whole: tests/e2e (SilRestart) and
// tests/ground/test_warm_restart.cpp.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "calib/app/checkpoint_store.hpp"
#include "calib/app/task_node.hpp"
#include "calib/dds/environment.hpp"

namespace calib {
namespace {

namespace fs = std::filesystem;
using app::CheckpointLoad;
using app::CheckpointStore;

constexpr std::uint32_t kFormat = 7;
constexpr std::size_t kPayload = 1000;

class Checkpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("checkpoint-" + std::to_string(getpid()) + "-" +
                                             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "task.checkpoint").string();
    store_ = std::make_unique<CheckpointStore>();
    ASSERT_TRUE(store_->set_path(path_.c_str()));
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A saved checkpoint with payload bytes 0, 1, 2, ...
  void save_pattern() {
    for (std::size_t i = 0; i < kPayload; ++i) store_->payload()[i] = static_cast<std::uint8_t>(i * 7 + 3);
    ASSERT_TRUE(store_->save(kFormat, kPayload));
  }
  std::vector<char> file() const {
    std::ifstream f(path_, std::ios::binary);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
  }
  void write(const std::vector<char>& bytes) const {
    std::ofstream f(path_, std::ios::binary | std::ios::trunc);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  CheckpointLoad load() { return store_->load(kFormat, kPayload); }

  fs::path dir_;
  std::string path_;
  std::unique_ptr<CheckpointStore> store_;
};

TEST_F(Checkpoint, SaveThenLoadGivesThePayloadBack) {
  EXPECT_EQ(load(), CheckpointLoad::kMissing);
  save_pattern();
  EXPECT_FALSE(fs::exists(path_ + ".tmp"));  // renamed over the checkpoint
  EXPECT_EQ(file().size(), CheckpointStore::kHeaderBytes + kPayload);
  auto fresh = std::make_unique<CheckpointStore>();
  ASSERT_TRUE(fresh->set_path(path_.c_str()));
  ASSERT_EQ(fresh->load(kFormat, kPayload), CheckpointLoad::kValid);
  for (std::size_t i = 0; i < kPayload; ++i) ASSERT_EQ(fresh->payload()[i], static_cast<std::uint8_t>(i * 7 + 3)) << i;
}

TEST_F(Checkpoint, TruncatedFilesAreRefused) {
  save_pattern();
  const std::vector<char> whole = file();
  for (const std::size_t n : {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{23},
                              CheckpointStore::kHeaderBytes, whole.size() - 1}) {
    write(std::vector<char>(whole.begin(), whole.begin() + static_cast<std::ptrdiff_t>(n)));
    EXPECT_EQ(load(), CheckpointLoad::kTruncated) << n << " bytes";
  }
}

TEST_F(Checkpoint, EveryCorruptByteIsRefused) {
  save_pattern();
  const std::vector<char> whole = file();
  // Magic: not a checkpoint; format and size: another build; CRC, payload: corrupt.
  const struct {
    std::size_t at;
    CheckpointLoad expected;
  } cases[] = {{0, CheckpointLoad::kNotACheckpoint}, {7, CheckpointLoad::kNotACheckpoint},
               {8, CheckpointLoad::kWrongVersion},   {12, CheckpointLoad::kWrongVersion},
               {16, CheckpointLoad::kCorrupt},       {CheckpointStore::kHeaderBytes, CheckpointLoad::kCorrupt},
               {whole.size() - 1, CheckpointLoad::kCorrupt}};
  for (const auto& c : cases) {
    std::vector<char> bad = whole;
    bad[c.at] = static_cast<char>(bad[c.at] ^ 0x10);
    write(bad);
    EXPECT_EQ(load(), c.expected) << "byte " << c.at;
  }
  // One byte more, another format, another payload size.
  std::vector<char> longer = whole;
  longer.push_back('x');
  write(longer);
  EXPECT_EQ(load(), CheckpointLoad::kWrongVersion);
  write(whole);
  EXPECT_EQ(store_->load(kFormat + 1, kPayload), CheckpointLoad::kWrongVersion);
  EXPECT_EQ(store_->load(kFormat, kPayload - 1), CheckpointLoad::kWrongVersion);
  EXPECT_EQ(load(), CheckpointLoad::kValid);
}

TEST_F(Checkpoint, ATornSaveLeavesThePreviousCheckpoint) {
  save_pattern();
  // A reset during the next save leaves a partial temporary file only.
  std::ofstream(path_ + ".tmp", std::ios::binary) << "CALIBCKP partial";
  EXPECT_EQ(load(), CheckpointLoad::kValid);
  // A save into a folder that is gone fails and says so.
  auto lost = std::make_unique<CheckpointStore>();
  ASSERT_TRUE(lost->set_path((dir_ / "no-such-folder" / "task.checkpoint").string().c_str()));
  EXPECT_FALSE(lost->save(kFormat, kPayload));
  EXPECT_EQ(lost->load(kFormat, kPayload), CheckpointLoad::kMissing);
  EXPECT_FALSE(lost->set_path(""));
  EXPECT_FALSE(lost->enabled());
}

// The node: a bad checkpoint is reported on its health and the task starts cold.
TEST_F(Checkpoint, TaskNodeReportsARefusedCheckpointAndStartsCold) {
  const std::string tag = "checkpoint-" + std::to_string(getpid());
  setenv("CALIB_DDS_TAG", tag.c_str(), 1);
  dds::ensure_cyclone_config();
  write({'n', 'o', 't', ' ', 'o', 'n', 'e'});
  app::TaskNodeOptions opt;
  opt.domain = 166;
  opt.verbose = false;
  opt.checkpoint_path = path_.c_str();
  auto node = std::make_unique<app::TaskNode>();
  ASSERT_TRUE(node->init(opt));
  EXPECT_EQ(node->link().checkpoint_load, static_cast<std::uint8_t>(CheckpointLoad::kNotACheckpoint));
  EXPECT_EQ(node->task().state(), TaskState::kUninitialised);

  fs::remove(path_);
  auto first = std::make_unique<app::TaskNode>();
  ASSERT_TRUE(first->init(opt));
  EXPECT_EQ(first->link().checkpoint_load, static_cast<std::uint8_t>(CheckpointLoad::kMissing));
}

}  // namespace
}  // namespace calib
