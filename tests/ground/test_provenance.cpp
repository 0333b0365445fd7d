// The provenance record every report carries (calib/ground/provenance.hpp) and
// the scenario file's SHA-256 it names (calib/sim/digest.hpp).
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>

#include <unistd.h>

#include "calib/common/build_info.hpp"
#include "calib/ground/provenance.hpp"
#include "calib/ground/report.hpp"
#include "calib/sim/digest.hpp"
#include "calib/sim/scenario.hpp"
#include "process.hpp"

using namespace calib;
using namespace calib::ground;

namespace {

const std::string kTable3 = std::string(CALIB_SCENARIO_DIR) + "/table3.toml";

// `sha256sum FILE`'s digest: an implementation independent of the one under
// test, run with an argument vector (no shell) by the tests' process helper.
std::string coreutils_sha256(const std::string& path) {
  const std::string log = ::testing::TempDir() + "sha256sum-" + std::to_string(getpid()) + ".log";
  test::Process p({"/usr/bin/sha256sum", path}, log);
  const auto rc = p.wait_for(30.0);
  const std::string out = p.log();
  std::remove(log.c_str());
  return rc == 0 && out.size() >= 64 ? out.substr(0, 64) : "";
}

}  // namespace

// FIPS 180-4 examples (NIST CSRC "SHA256.pdf") and the empty string.
TEST(Digest, Sha256OfTheStandardsExamples) {
  EXPECT_EQ(sim::sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sim::sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sim::sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Digest, LoadScenarioRecordsTheFileAndTheHashOfItsBytes) {
  const sim::ScenarioConfig cfg = sim::load_scenario(kTable3);
  EXPECT_EQ(cfg.source.file, kTable3);
  const std::string want = coreutils_sha256(kTable3);
  ASSERT_EQ(want.size(), 64u) << "sha256sum did not run";
  EXPECT_EQ(cfg.source.sha256, want);
  // Parsed from text: no file, no hash.
  std::ifstream in(kTable3);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_TRUE(sim::parse_scenario(text.str(), "x").source.sha256.empty());
}

TEST(Provenance, ShellQuotingReadsBackAsOneArgument) {
  EXPECT_EQ(shell_quoted("--out=dir/a.b"), "--out=dir/a.b");
  EXPECT_EQ(shell_quoted(""), "''");
  EXPECT_EQ(shell_quoted("a b"), "'a b'");
  EXPECT_EQ(shell_quoted("it's"), "'it'\\''s'");
  EXPECT_EQ(shell_quoted("a\nb'\\"), "$'a\\x0ab\\'\\\\'");
  EXPECT_EQ(shell_quoted("x;rm"), "'x;rm'");
}

TEST(Provenance, Iso8601UtcWithMilliseconds) {
  using std::chrono::milliseconds;
  using std::chrono::system_clock;
  EXPECT_EQ(iso8601_utc(system_clock::time_point(milliseconds(1234))), "1970-01-01T00:00:01.234Z");
  // 2024-02-29 23:59:59 UTC (a leap day) is 1709251199 s after the epoch.
  EXPECT_EQ(iso8601_utc(system_clock::time_point(milliseconds(1709251199999LL))), "2024-02-29T23:59:59.999Z");
}

TEST(Provenance, RecordOfTheInvocation) {
  const char* argv[] = {"/opt/calib/bin/calib-ground", "paper", "--table", "3", "--out", "my dir"};
  record_invocation(6, argv);
  const sim::ScenarioSource src{kTable3, sim::sha256_hex("abc")};
  const Provenance a = provenance(src);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const Provenance b = provenance(src);
  EXPECT_EQ(a.program, "calib-ground");
  EXPECT_EQ(a.command_line, "/opt/calib/bin/calib-ground paper --table 3 --out 'my dir'");
  EXPECT_EQ(a.version, calib::version());
  EXPECT_EQ(a.git_hash, calib::git_hash());
  EXPECT_EQ(a.git_describe, calib::git_describe());
  EXPECT_EQ(a.scenario_file, kTable3);
  EXPECT_EQ(a.scenario_sha256, src.sha256);
  EXPECT_TRUE(std::regex_match(a.started_utc, std::regex(R"(\d{4}-\d\d-\d\dT\d\d:\d\d:\d\d\.\d{3}Z)"))) << a.started_utc;
  EXPECT_EQ(a.started_utc, b.started_utc);  // the start of the program, not of the record
  EXPECT_GE(a.wall_s, 0.0);
  EXPECT_GE(b.wall_s - a.wall_s, 0.015);
}

TEST(Provenance, CsvCommentsOneLinePerKeyBeforeTheNotes) {
  Provenance p;
  p.program = "calib-ground";
  p.version = "9.9.9";
  p.command_line = "calib-ground x";
  p.scenario_sha256 = "ab";
  p.started_utc = "2024-01-01T00:00:00.000Z";
  p.wall_s = 1.5;
  const std::string c = csv_comments(p, {{"seed", "7"}, {"note", "two\nlines"}});
  EXPECT_EQ(c,
            "# program: calib-ground\n# version: 9.9.9\n# git_describe: \n# git_hash: \n"
            "# command_line: calib-ground x\n# scenario_file: \n# scenario_sha256: ab\n"
            "# started_utc: 2024-01-01T00:00:00.000Z\n# wall_s: 1.500\n# seed: 7\n# note: two lines\n");
}

TEST(Provenance, JsonReportCarriesTheRecordBesideTheRows) {
  const std::string path = testing::TempDir() + "calib_provenance_report.json";
  Provenance p = provenance(sim::ScenarioSource{"f.toml", "cd"});
  TableRow row{"onboard", 1, Vec3(1, 2, 3), Vec3(4, 5, 6), 10, "arcsec"};
  write_json(path, 3, "table3", 10, 1, {row}, p);
  std::ifstream f(path);
  const nlohmann::json j = nlohmann::json::parse(f);
  ASSERT_TRUE(j.contains("provenance"));
  const auto& jp = j["provenance"];
  EXPECT_EQ(jp["scenario_file"], "f.toml");
  EXPECT_EQ(jp["scenario_sha256"], "cd");
  EXPECT_EQ(jp["version"], calib::version());
  EXPECT_EQ(jp["started_utc"], p.started_utc);
  EXPECT_DOUBLE_EQ(jp["wall_s"].get<double>(), p.wall_s);
  for (const char* k : {"program", "git_describe", "git_hash", "command_line"}) EXPECT_TRUE(jp.contains(k)) << k;
  EXPECT_EQ(j["rows"][0]["mean"][2].get<double>(), 3.0);
  std::remove(path.c_str());
}
