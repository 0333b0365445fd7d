// The DDS configuration check every calib-* program runs before its first
// entity (fsw/dds/environment.hpp): a list naming a missing, empty or
// non-regular file is refused with the file's name; inline XML and names left
// to Cyclone's own ${} expansion pass.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"

namespace {

namespace fs = std::filesystem;
using calib::dds::check_cyclone_uri;

class CycloneUriCheck : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::path(::testing::TempDir()) / ("calib_env_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    good_ = (dir_ / "good.xml").string();
    empty_ = (dir_ / "empty.xml").string();
    std::ofstream(good_) << "<CycloneDDS/>\n";
    std::ofstream(empty_).close();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // "ok", or the reason the check gave.
  static std::string check(const std::string& uri) {
    char why[512] = "untouched";
    return check_cyclone_uri(uri.c_str(), why, sizeof why) ? std::string("ok") : std::string(why);
  }
  fs::path dir_;
  std::string good_, empty_;
};

TEST_F(CycloneUriCheck, AReadableFileWithOrWithoutSchemePasses) {
  EXPECT_EQ(check("file://" + good_), "ok");
  EXPECT_EQ(check(good_), "ok");
  EXPECT_EQ(check(" file://" + good_ + " , " + good_ + " "), "ok");
}

TEST_F(CycloneUriCheck, TheRepositoryConfigPasses) {
  EXPECT_EQ(check(std::string("file://") + calib::dds::repo_cyclone_config_path()), "ok");
}

TEST_F(CycloneUriCheck, AMissingFileIsRefusedByName) {
  const std::string missing = (dir_ / "missing.xml").string();
  const std::string why = check("file://" + missing);
  EXPECT_NE(why.find(missing), std::string::npos) << why;
  EXPECT_NE(why.find("cannot open"), std::string::npos) << why;
}

TEST_F(CycloneUriCheck, AnEmptyFileADirectoryAndAnEmptyVariableAreRefused) {
  // Cyclone would take the first two silently, with its defaults (every interface).
  EXPECT_NE(check("file://" + empty_).find("empty"), std::string::npos);
  EXPECT_NE(check("file://" + dir_.string()).find("not a regular file"), std::string::npos);
  EXPECT_NE(check("").find("not set"), std::string::npos);
  EXPECT_NE(check("file://").find("empty"), std::string::npos);
}

TEST_F(CycloneUriCheck, EveryFileOfAListIsChecked) {
  const std::string missing = (dir_ / "second.xml").string();
  const std::string why = check("file://" + good_ + ",file://" + missing);
  EXPECT_NE(why.find(missing), std::string::npos) << why;
}

TEST_F(CycloneUriCheck, InlineXmlAndCycloneExpandedNamesAreNotFiles) {
  EXPECT_EQ(check("<CycloneDDS><Domain Id=\"any\"/></CycloneDDS>"), "ok");
  EXPECT_EQ(check("file://" + good_ + ",<Discovery><Peers><Peer Address=\"127.0.0.1\"/></Peers></Discovery>"), "ok");
  EXPECT_EQ(check("file://${CALIB_SOME_DIR}/x.xml"), "ok");
}

// The two-host rig's profile names a non-loopback interface: refused outside
// the network namespaces its test makes (this test runs in the machine's own).
TEST_F(CycloneUriCheck, TheRigProfileIsRefusedOnThisMachinesNetwork) {
  const std::string why = check(std::string("file://") + CALIB_RIG_PROFILE);
  EXPECT_NE(why.find("network namespaces only"), std::string::npos) << why;
}

}  // namespace

// Not only the programs: no participant of any process is created on the rig
// profile in this (the machine's own) network namespace, nor on a missing file.
TEST(ParticipantConfig, NoParticipantOnTheRigProfileOutsideItsNamespaces) {
  const char* before = std::getenv("CYCLONEDDS_URI");
  const std::string saved = before != nullptr ? before : "";
  setenv("CYCLONEDDS_URI", (std::string("file://") + CALIB_RIG_PROFILE).c_str(), 1);
  const calib::dds::Participant on_rig(0);
  EXPECT_FALSE(on_rig.ok());
  EXPECT_EQ(on_rig.get(), DDS_RETCODE_PRECONDITION_NOT_MET);
  setenv("CYCLONEDDS_URI", "file:///nonexistent/calib/cyclonedds.xml", 1);
  EXPECT_FALSE(calib::dds::Participant(0).ok());
  if (before != nullptr) {
    setenv("CYCLONEDDS_URI", saved.c_str(), 1);
  } else {
    unsetenv("CYCLONEDDS_URI");
  }
}
