// Attacks on the rig's DDS Security profile (docs/security.md): the three
// processes with the test PKI that tools/security/make_test_pki.sh makes into
// the build directory (CTest fixture), over the repository's loopback config,
// a domain per run and a discovery tag per test. Every wait is bounded and
// every child is killed if a test fails early (Process's destructor).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/dds/convert.hpp"
#include "calib/dds/entities.hpp"
#include "calib/dds/environment.hpp"
#include "calib/dds/node.hpp"
#include "calib/dds/security.hpp"
#include "calib/sim/dds/sil_run.hpp"
#include "process.hpp"

using calib::test::now_s;
using calib::test::Process;
namespace fs = std::filesystem;
namespace cdds = calib::dds;

namespace {

const fs::path kPki = CALIB_SECURITY_PKI_DIR;

// estimates.csv without its first column, the run id (drawn afresh per run),
// and without the provenance comments ('#' lines: command line and times differ).
std::string without_run_ids(const std::string& csv) {
  const std::string rows = std::regex_replace(csv, std::regex("(^|\n)(#[^\n]*\n)+"), "$1");
  return std::regex_replace(rows, std::regex("(^|\n)[^,\n]*,"), "$1,");
}

class Security : public ::testing::Test {
 protected:
  void SetUp() override {
    name_ = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    const std::string tag = "sec-" + std::to_string(getpid()) + "-" + name_;
    setenv("CALIB_DDS_TAG", tag.c_str(), 1);
    unsetenv(cdds::kSecurityEnv);  // each process gets its PKI explicitly, or none
    cdds::ensure_cyclone_config();
    out_ = fs::path(CALIB_SECURITY_OUT_DIR) / name_;
    fs::remove_all(out_);
    fs::create_directories(out_);
    ASSERT_TRUE(fs::exists(kPki / "governance.p7s")) << "no test PKI in " << kPki << " (fixture security.make_pki)";
  }

  std::string log(const std::string& what) const { return (out_ / (what + ".log")).string(); }

  static std::vector<std::string> with_security(std::vector<std::string> a, const std::string& pki) {
    if (!pki.empty()) a.insert(a.end(), {"--security", pki});
    return a;
  }
  Process task(const std::string& run, int domain, const std::string& pki, double idle_s = 60.0) const {
    return Process(with_security({CALIB_TASK_EXE, "--domain", std::to_string(domain), "--idle-timeout-s",
                                  std::to_string(idle_s)},
                                 pki),
                   log(run + "_task"));
  }
  Process monitor(const std::string& run, int domain, const std::string& pki) const {
    return Process(with_security({CALIB_GROUND_EXE, "monitor", "--domain", std::to_string(domain), "--out",
                                  (out_ / run).string(), "--timeout", "60", "--quiet", "--no-plot"},
                                 pki),
                   log(run + "_monitor"));
  }
  Process sim(const std::string& run, int domain, const std::string& pki) const {
    return Process(with_security({CALIB_SIM_EXE, "--domain", std::to_string(domain), "--progress-every", "0",
                                  "--wait-monitors", "1", "--discovery-timeout-s", "60"},
                                 pki),
                   log(run + "_sim"));
  }

  // Waits for the three processes of a run; all must exit 0.
  static void expect_run_ok(Process& s, Process& t, Process& m) {
    const auto rs = s.wait_for(120.0);
    ASSERT_TRUE(rs.has_value()) << "calib-sim did not finish\n" << s.log();
    EXPECT_EQ(*rs, 0) << s.log() << t.log();
    const auto rt = t.wait_for(20.0);
    ASSERT_TRUE(rt.has_value()) << "calib-task did not exit\n" << t.log();
    EXPECT_EQ(*rt, 0) << t.log();
    const auto rm = m.wait_for(20.0);
    ASSERT_TRUE(rm.has_value()) << "monitor did not end\n" << m.log();
    EXPECT_EQ(*rm, 0) << m.log();
  }

  // A whole run of the three processes; pki empty: plain.
  void run(const std::string& run_name, int domain, const std::string& pki) const {
    Process t = task(run_name, domain, pki);
    Process m = monitor(run_name, domain, pki);
    Process s = sim(run_name, domain, pki);
    ASSERT_TRUE(t.started() && m.started() && s.started());
    expect_run_ok(s, t, m);
  }

  std::string file(const std::string& run_name, const char* f) const {
    std::ifstream in(out_ / run_name / f);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }

  // The numbers two runs must share bit for bit: every estimate row the
  // monitor logged (%.17g, which round-trips) and the final theta_hat and
  // C_EK as hex floats.
  void expect_same_estimates(const std::string& a, const std::string& b) const {
    const std::string ea = without_run_ids(file(a, "estimates.csv"));
    const std::string eb = without_run_ids(file(b, "estimates.csv"));
    ASSERT_GT(std::count(ea.begin(), ea.end(), '\n'), 10) << "too few estimates in run " << a;
    EXPECT_EQ(ea, eb) << "estimates.csv of runs " << a << " and " << b << " differ";
    const nlohmann::json sa = nlohmann::json::parse(file(a, "summary.json"), nullptr, false);
    const nlohmann::json sb = nlohmann::json::parse(file(b, "summary.json"), nullptr, false);
    ASSERT_TRUE(sa.contains("final") && sb.contains("final")) << sa.dump() << sb.dump();
    EXPECT_EQ(sa["ended"], "end_of_run");
    EXPECT_EQ(sb["ended"], "end_of_run");
    EXPECT_EQ(sa["final"]["seq"], sb["final"]["seq"]);
    EXPECT_EQ(sa["final"]["theta_hat_hex"], sb["final"]["theta_hat_hex"]);
    EXPECT_EQ(sa["final"]["C_EK_hex"], sb["final"]["C_EK_hex"]);
  }

  std::string name_;
  fs::path out_;
};

// (a) A secure run end to end, and the same run plain: the same numbers, bit
// for bit (security must not change a number). The monitor takes its PKI from
// $CALIB_DDS_SECURITY here, the other two from --security.
TEST_F(Security, SecureRunIsBitIdenticalToPlainRun) {
  run("plain", 181, "");
  {
    Process t = task("secure", 182, kPki.string());
    setenv(cdds::kSecurityEnv, kPki.c_str(), 1);
    Process m = monitor("secure", 182, "");
    unsetenv(cdds::kSecurityEnv);
    Process s = sim("secure", 182, kPki.string());
    ASSERT_TRUE(t.started() && m.started() && s.started());
    expect_run_ok(s, t, m);
    EXPECT_NE(t.log().find("security " + kPki.string()), std::string::npos) << t.log();
    EXPECT_NE(m.log().find("security " + kPki.string()), std::string::npos) << m.log();
    EXPECT_NE(s.log().find("security " + kPki.string()), std::string::npos) << s.log();
  }
  expect_same_estimates("plain", "secure");
}

// A participant without a certificate, in this process, with forged writers
// of everything that would hurt most, and a reader of the task's health (a
// topic it does not write itself: its own writers match its own readers).
struct Rogue {
  cdds::Participant p;
  cdds::WriterPort<calib_msg_MarkerCatalogue> w_cat;
  cdds::WriterPort<calib_msg_CalibrationConfig> w_cfg;
  cdds::WriterPort<calib_msg_SimTick> w_tick;
  cdds::WriterPort<calib_msg_CalibrationEstimate> w_est;
  cdds::ReaderPort<calib_msg_TaskHealth, 8> r_health;
  std::unique_ptr<calib_msg_MarkerCatalogue> cat = std::make_unique<calib_msg_MarkerCatalogue>();
  std::unique_ptr<calib_msg_CalibrationConfig> cfg = std::make_unique<calib_msg_CalibrationConfig>();
  int published{0};
  int most_matched{0};
  int health_heard{0};

  explicit Rogue(int domain) : p(domain) {}
  dds_return_t create() { return cdds::create_ports(p, w_cat, w_cfg, w_tick, w_est, r_health); }

  // The run's real set-up with every marker moved 100 m and f* off by 1 % (run id set by attack()).
  void forge() {
    const calib::sil::SilRun run = calib::sil::make_sil_run(calib::sil::SilOptions{});
    std::vector<calib::CatalogueEntry> moved = run.v.catalogue;
    for (calib::CatalogueEntry& e : moved) e.r_J += calib::Vec3(100.0, 100.0, 100.0) / std::sqrt(3.0);
    ASSERT_EQ(cdds::to_msg(moved.data(), static_cast<int>(moved.size()), 0, *cat), calib::Status::kOk);
    cdds::RunSetup setup = run.setup;
    setup.camera.focal_length_m *= 1.01;
    cdds::to_msg(setup, 0, run.cfg.name.c_str(), *cfg);
  }
  // One round of forgeries for run_id; remembers the most remote endpoints any of them matched.
  void attack(std::uint32_t run_id, std::uint32_t round) {
    cat->run_id = run_id;
    cfg->run_id = run_id;
    calib_msg_SimTick tick{};
    tick.run_id = run_id;
    tick.seq = round;
    tick.t = 1e6;
    tick.last = true;
    calib_msg_CalibrationEstimate est{};
    est.run_id = run_id;
    est.seq = 100000 + round;
    est.tick_seq = round;
    est.theta_hat[0] = 0.01;
    for (int i = 0; i < 9; i += 4) est.C_EK[i] = 1.0;
    published += (w_cat.write(*cat) == DDS_RETCODE_OK) + (w_cfg.write(*cfg) == DDS_RETCODE_OK) +
                 (w_tick.write(tick) == DDS_RETCODE_OK) + (w_est.write(est) == DDS_RETCODE_OK);
    for (const int m : {w_cat.writer.matched(), w_cfg.writer.matched(), w_tick.writer.matched(),
                        w_est.writer.matched(), r_health.reader.matched()}) {
      most_matched = std::max(most_matched, m);
    }
    (void)r_health.drain([&](const calib_msg_TaskHealth&) { ++health_heard; });
  }
};

// The run id calib-sim printed ("run 0x%08x: ..."), 0 until it did.
std::uint32_t run_id_from_log(const std::string& log) {
  std::smatch m;
  if (!std::regex_search(log, m, std::regex("run 0x([0-9a-f]{8})"))) return 0;
  return static_cast<std::uint32_t>(std::stoul(m[1].str(), nullptr, 16));
}

// (b) A participant without a certificate, same domain and tag, publishes a
// forged catalogue (markers moved 100 m), config, SimTick{last} and estimate
// with the run's own id all through a secure run: it matches nobody, hears
// nothing, and the run's estimates are bit-identical to a clean secure run's.
TEST_F(Security, UncertifiedParticipantMatchesNobodyAndChangesNothing) {
  run("clean", 183, kPki.string());
  const int domain = 184;
  Rogue rogue(domain);
  ASSERT_EQ(rogue.create(), DDS_RETCODE_OK);
  rogue.forge();
  Process t = task("attacked", domain, kPki.string());
  Process m = monitor("attacked", domain, kPki.string());
  Process s = sim("attacked", domain, kPki.string());
  ASSERT_TRUE(t.started() && m.started() && s.started());
  std::uint32_t run_id = 0;
  const double end = now_s() + 120.0;
  for (std::uint32_t round = 1; s.running() && now_s() < end; ++round) {
    if (run_id == 0) run_id = run_id_from_log(s.log());
    if (run_id != 0) rogue.attack(run_id, round);
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  expect_run_ok(s, t, m);
  ASSERT_NE(run_id, 0u) << s.log();
  EXPECT_GE(rogue.published, 4 * 5) << "the rogue must have been writing during the run (5 rounds at least)";
  EXPECT_EQ(rogue.most_matched, 0) << "a participant without a certificate matched a secure endpoint";
  EXPECT_EQ(rogue.health_heard, 0) << "a participant without a certificate heard the task";
  expect_same_estimates("clean", "attacked");
}

// The control of (b): without security the same rogue is heard by calib-task
// (its config writer matches the task's reader), so (b) can fail.
TEST_F(Security, UncertifiedParticipantIsHeardWithoutSecurity) {
  const int domain = 185;
  Process t = task("plain", domain, "", 20.0);
  Rogue rogue(domain);
  ASSERT_EQ(rogue.create(), DDS_RETCODE_OK);
  const double end = now_s() + 20.0;
  while ((rogue.w_cfg.writer.matched() < 1 || rogue.r_health.reader.matched() < 1) && now_s() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  EXPECT_GE(rogue.w_cfg.writer.matched(), 1) << t.log();
  EXPECT_GE(rogue.r_health.reader.matched(), 1) << t.log();
  t.signal(SIGTERM);
  ASSERT_TRUE(t.wait_for(10.0).has_value());
}

// What a role may create, checked in a process of its own: Cyclone 0.10's
// access-control plugin keeps one permissions document per process and domain
// (operator_process.hpp), so each role gets a child (a "threadsafe" death
// test re-executes this test binary). Exit 0 iff every check held; a failed
// check is printed.
struct RoleChecks {
  cdds::Participant p;
  bool ok{true};
  explicit RoleChecks(cdds::SecurityRole role) {
    const std::string dir = kPki.string();
    ok = cdds::create_participant(186, cdds::SecurityIdentity{dir.c_str(), role}, p) == DDS_RETCODE_OK;
    if (!ok) std::fprintf(stderr, "CHECK FAILED: participant of role %s\n", cdds::role_name(role));
  }
  void expect(bool held, const char* what) {
    if (!held) std::fprintf(stderr, "CHECK FAILED: %s\n", what);
    ok = ok && held;
  }
  // Topic and writer; the return code of the first that failed.
  template <class Msg>
  dds_return_t writer() const {
    cdds::WriterPort<Msg> w;
    return w.create(p);
  }
  // The topic is granted (the role reads it) but dds_create_writer is refused.
  template <class Msg>
  bool only_the_writer_refused() const {
    const cdds::Topic t = cdds::Topic::of<Msg>(p);
    const cdds::Writer<Msg> w(p, t);
    return t.ok() && w.error() == DDS_RETCODE_NOT_ALLOWED_BY_SECURITY;
  }
  template <class Msg>
  dds_return_t reader() const {
    cdds::ReaderPort<Msg, 1> r;
    return r.create(p);
  }
};

int check_monitor() {
  RoleChecks c(cdds::SecurityRole::kMonitor);
  c.expect(c.writer<calib_msg_CentroidBatch>() != DDS_RETCODE_OK, "a monitor must not write centroids");
  c.expect(c.only_the_writer_refused<calib_msg_CalibrationEstimate>(), "a monitor reads the estimate, never writes it");
  c.expect(c.reader<calib_msg_CalibrationConfig>() != DDS_RETCODE_OK, "a monitor does not read the run set-up");
  c.expect(c.reader<calib_msg_TickAck>() == DDS_RETCODE_OK, "a monitor reads acks (to tell the task's writer apart)");
  c.expect(c.reader<calib_msg_CalibrationEstimate>() == DDS_RETCODE_OK, "a monitor reads the estimate");
  c.expect(c.reader<calib_msg_Truth>() == DDS_RETCODE_OK, "a monitor reads the truth");
  return c.ok ? 0 : 1;
}
int check_sim() {
  RoleChecks c(cdds::SecurityRole::kSim);
  c.expect(c.writer<calib_msg_CalibrationConfig>() != DDS_RETCODE_OK, "a sim must not write the config");
  c.expect(c.writer<calib_msg_MarkerCatalogue>() != DDS_RETCODE_OK, "a sim must not write the catalogue");
  c.expect(c.only_the_writer_refused<calib_msg_TaskHealth>(), "a sim reads health, never writes it");
  c.expect(c.writer<calib_msg_CentroidBatch>() == DDS_RETCODE_OK, "a sim writes centroids");
  c.expect(c.writer<calib_msg_SimTick>() == DDS_RETCODE_OK, "a sim writes ticks");
  return c.ok ? 0 : 1;
}
int check_task() {
  RoleChecks c(cdds::SecurityRole::kTask);
  c.expect(c.only_the_writer_refused<calib_msg_CalibrationConfig>(), "a task reads the config, never writes it");
  c.expect(c.only_the_writer_refused<calib_msg_CentroidBatch>(), "a task reads centroids, never writes them");
  c.expect(c.writer<calib_msg_CalibrationEstimate>() == DDS_RETCODE_OK, "a task writes the estimate");
  return c.ok ? 0 : 1;
}
int check_operator() {
  RoleChecks c(cdds::SecurityRole::kOperator);
  c.expect(c.writer<calib_msg_CalibrationConfig>() == DDS_RETCODE_OK, "the operator writes the config");
  c.expect(c.writer<calib_msg_MarkerCatalogue>() == DDS_RETCODE_OK, "the operator writes the catalogue");
  c.expect(c.writer<calib_msg_CalibrationEstimate>() != DDS_RETCODE_OK, "the operator does not write estimates");
  return c.ok ? 0 : 1;
}

// (c) Access control on our own side: an identity cannot create a writer its
// permissions do not grant (the topic may be refused already when the role
// has no rule for it at all; when it reads the topic, dds_create_writer itself
// is refused). Each refusal has its granted counterpart.
TEST_F(Security, PermissionsRefuseWritersTheRoleIsNotGranted) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(std::exit(check_monitor()), ::testing::ExitedWithCode(0), "") << "role monitor";
  EXPECT_EXIT(std::exit(check_sim()), ::testing::ExitedWithCode(0), "") << "role sim";
  EXPECT_EXIT(std::exit(check_task()), ::testing::ExitedWithCode(0), "") << "role task";
  EXPECT_EXIT(std::exit(check_operator()), ::testing::ExitedWithCode(0), "") << "role operator";
}

// (d) An identity of another CA, an expired identity and tampered permissions:
// calib-task refuses to start, exit 1, and says which role and which files;
// Cyclone's own line names the check.
struct Refusal {
  const char* tree;
  const char* cyclone_says;  // part of Cyclone's log line naming the failed check
};
void PrintTo(const Refusal& r, std::ostream* os) { *os << r.tree; }
class SecurityRefusal : public Security, public ::testing::WithParamInterface<Refusal> {};

TEST_P(SecurityRefusal, TaskRefusesToStart) {
  const fs::path tree = kPki / "attack" / GetParam().tree;
  Process t = task("task", 187, tree.string(), 5.0);
  const auto rc = t.wait_for(30.0);
  ASSERT_TRUE(rc.has_value()) << "calib-task did not exit\n" << t.log();
  EXPECT_EQ(*rc, 1) << t.log();
  const std::string log = t.log();
  EXPECT_NE(log.find("role 'task': DDS Security refused the participant"), std::string::npos) << log;
  EXPECT_NE(log.find((tree / "task" / "cert.pem").string()), std::string::npos) << log;
  EXPECT_NE(log.find((tree / "task" / "permissions.p7s").string()), std::string::npos) << log;
  EXPECT_NE(log.find(GetParam().cyclone_says), std::string::npos) << log;
  EXPECT_NE(log.find("cannot create a participant"), std::string::npos) << log;
}

INSTANTIATE_TEST_SUITE_P(Attacks, SecurityRefusal,
                         ::testing::Values(Refusal{"other_ca", "unable to get local issuer certificate"},
                                           Refusal{"expired", "certificate has expired"},
                                           Refusal{"tampered", "PKCS7_verify:signature failure"}),
                         [](const auto& p) { return std::string(p.param.tree); });

// A missing PKI file is named before Cyclone is asked; the sim (two roles) and
// the monitor refuse to start the same way.
TEST_F(Security, MissingFilesAreNamed) {
  const fs::path broken = out_ / "pki";
  fs::copy(kPki, broken, fs::copy_options::recursive);
  fs::remove(broken / "operator" / "key.pem");
  Process s(with_security({CALIB_SIM_EXE, "--domain", "188", "--discovery-timeout-s", "5"}, broken.string()),
            log("sim"));
  const auto rs = s.wait_for(30.0);
  ASSERT_TRUE(rs.has_value()) << s.log();
  EXPECT_EQ(*rs, 1) << s.log();
  EXPECT_NE(s.log().find("role 'operator', private key " + (broken / "operator" / "key.pem").string() +
                         ": cannot be read"),
            std::string::npos)
      << s.log();

  Process m(with_security({CALIB_GROUND_EXE, "monitor", "--domain", "188", "--out", (out_ / "m").string(),
                           "--timeout", "5", "--no-plot"},
                          (out_ / "no_such_dir").string()),
            log("monitor"));
  const auto rm = m.wait_for(30.0);
  ASSERT_TRUE(rm.has_value()) << m.log();
  EXPECT_EQ(*rm, 1) << m.log();
  EXPECT_NE(m.log().find("role 'monitor': " + (out_ / "no_such_dir").string() + ": PKI directory not found"),
            std::string::npos)
      << m.log();
}

}  // namespace
