// Shard arithmetic, the merge's missing-shard message and the sweep spec hash.
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "cli_common.h"
#include "shard.h"
#include "sweep_spec.h"

namespace pantilt::apps {
namespace {

TEST(Shard, ParsesIndexAndCount) {
  const Shard s = ParseShard("2/8");
  EXPECT_EQ(s.index, 2);
  EXPECT_EQ(s.count, 8);
  EXPECT_EQ(s.Name(), "2/8");
}

TEST(Shard, RejectsMalformedOrOutOfRange) {
  for (const char* bad : {"8/8", "-1/4", "1/0", "1", "1/", "/4", "1/4x", "a/4", "1/99999999999"}) {
    EXPECT_THROW(ParseShard(bad), std::runtime_error) << bad;
  }
}

TEST(Shard, ShardsPartitionTheItems) {
  constexpr int kShards = 4;
  for (std::uint64_t k = 0; k < 20; ++k) {
    int holders = 0;
    for (int i = 0; i < kShards; ++i) holders += Shard{i, kShards}.Holds(k) ? 1 : 0;
    EXPECT_EQ(holders, 1) << "item " << k;
    EXPECT_TRUE((Shard{static_cast<int>(k % kShards), kShards}.Holds(k)));
  }
}

TEST(Shard, MissingMessageNamesShardsAndItems) {
  const std::string m = MissingShardsMessage({{1, "1001"}, {3, "1003"}, {5, "1005"}}, 4, "seed");
  EXPECT_NE(m.find("missing shards 1, 3 (of 4 merged): 3 seeds not in any shard file "
                   "(1001, 1003, 1005)"),
            std::string::npos)
      << m;
  EXPECT_NE(MissingShardsMessage({{2, "2"}}, 3, "setting").find("shards 2 (of 3 merged): 1 setting "),
            std::string::npos);
}

class SpecHashTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& name, const std::string& text) {
    const auto path = std::filesystem::path(::testing::TempDir()) / name;
    std::ofstream(path) << text;
    return path.string();
  }
  static constexpr const char* kSpec =
      "controller: servo\nscenarios: [line]\nseeds: [1, 2]\nset: {duration_s: 6}\n"
      "parameters:\n  controller.servo.K1: {values: [0.5, 1.0]}\n";
};

TEST_F(SpecHashTest, IgnoresLayoutAndComments) {
  const std::string a = SpecHash(ReadSweepSpec(Write("a.yaml", kSpec)));
  const std::string b = SpecHash(ReadSweepSpec(Write(
      "b.yaml", std::string("# the same sweep, reformatted\n") + kSpec + "\n\n# end\n")));
  EXPECT_EQ(a, b);
  EXPECT_EQ(a.size(), 16u);
}

TEST_F(SpecHashTest, ChangesWithWhatDecidesTheRuns) {
  const std::string base = SpecHash(ReadSweepSpec(Write("base.yaml", kSpec)));
  const std::string spec(kSpec);
  auto with = [&](const std::string& from, const std::string& to) {
    std::string changed = spec;
    changed.replace(changed.find(from), from.size(), to);
    return SpecHash(ReadSweepSpec(Write("changed.yaml", changed)));
  };
  EXPECT_NE(base, with("duration_s: 6", "duration_s: 5"));  // a fixed override
  EXPECT_NE(base, with("[1, 2]", "[1, 3]"));                // the seeds
  EXPECT_NE(base, with("[line]", "[circle]"));              // the scenarios
  EXPECT_NE(base, with("1.0]", "1.0000001]"));              // a parameter value
  EXPECT_NE(base, with("servo\n", "mpc-ceres\n"));          // the controller
}

}  // namespace
}  // namespace pantilt::apps

namespace cli_tests {

namespace fs = std::filesystem;
using pantilt::apps::OutputFolder;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pantilt_cli_test_" + name);
  fs::remove_all(dir);
  return dir;
}

TEST(OutputFolder, AFailedRunTakesBackTheFoldersItMadeAndLeavesNoResult) {
  const fs::path root = FreshDir("failed");
  {
    OutputFolder out(root / "a" / "b");
    out.Write("summary.json", "{}");
    EXPECT_FALSE(fs::exists(root / "a" / "b" / "summary.json"));  // staged, not yet a result
  }  // no Commit: the run failed
  EXPECT_FALSE(fs::exists(root));
}

TEST(OutputFolder, ACommittedRunRenamesItsFilesAndKeepsOtherFiles) {
  const fs::path root = FreshDir("committed");
  fs::create_directories(root);
  std::ofstream(root / "notes.txt") << "mine";
  std::ofstream(root / "fig5_errors.png") << "old plot";
  {
    OutputFolder out(root);
    out.Write("trace.csv", "t\n");
    out.RemoveStale({"fig5_*.png"});
    out.Commit();
  }
  EXPECT_TRUE(fs::exists(root / "trace.csv"));
  EXPECT_TRUE(fs::exists(root / "notes.txt"));
  EXPECT_FALSE(fs::exists(root / "fig5_errors.png"));
  EXPECT_FALSE(fs::exists(root / ".trace.csv.tmp"));
  fs::remove_all(root);
}

TEST(OutputFolder, ACommitThatCannotRenameEveryFileRenamesNone) {
  const fs::path root = FreshDir("blocked");
  fs::create_directories(root / "report.md");  // a folder where a result goes
  {
    OutputFolder out(root);
    out.Write("results.csv", "a\n");
    out.Write("report.md", "b\n");
    EXPECT_THROW(out.Commit(), std::runtime_error);
  }
  EXPECT_FALSE(fs::exists(root / "results.csv"));
  EXPECT_FALSE(fs::exists(root / ".results.csv.tmp"));
  EXPECT_FALSE(fs::exists(root / ".report.md.tmp"));
  EXPECT_TRUE(fs::is_directory(root / "report.md"));  // not ours: left alone
  fs::remove_all(root);
}

TEST(OutputFolder, AFolderAtATemporaryNameIsNotRemoved) {
  const fs::path root = FreshDir("tmp-folder");
  fs::create_directories(root / ".trace.csv.tmp");
  {
    OutputFolder out(root);
    EXPECT_THROW(out.Write("trace.csv", "t\n"), std::runtime_error);
  }
  EXPECT_TRUE(fs::is_directory(root / ".trace.csv.tmp"));
  fs::remove_all(root);
}

TEST(StagedFile, WritesBesideThePathWithItsExtensionAndRenamesOnCommit) {
  const fs::path root = FreshDir("staged");
  const fs::path video = root / "sub" / "view.avi";
  {
    pantilt::apps::StagedFile file(video, "--video");
    EXPECT_EQ(file.Path(), root / "sub" / ".view.tmp.avi");
    std::ofstream(file.Path()) << "frames";
    EXPECT_FALSE(fs::exists(video));
    file.Commit();
  }
  EXPECT_TRUE(fs::exists(video));
  EXPECT_FALSE(fs::exists(root / "sub" / ".view.tmp.avi"));
  fs::remove_all(root);
}

TEST(StagedFile, WithoutACommitLeavesNoFileAndTakesBackItsFolder) {
  const fs::path root = FreshDir("staged-failed");
  {
    pantilt::apps::StagedFile file(root / "sub" / "view.avi", "--video");
    std::ofstream(file.Path()) << "half a video";
  }
  EXPECT_FALSE(fs::exists(root));
}

TEST(StagedFile, AnUnwritablePathFailsAtOnceNamingTheFlag) {
  try {
    pantilt::apps::StagedFile file("/proc/no-such/view.avi", "--video");
    FAIL() << "accepted an unwritable path";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("--video /proc/no-such/view.avi: cannot write"),
              std::string::npos)
        << e.what();
  }
}

TEST(CliHelp, TheLastLineNamesTheRequiredFlags) {
  CLI::App app{"test"};
  pantilt::apps::StandardFlags(app);
  std::string a, b;
  app.add_option("--a", a, "first")->required();
  app.add_option("--b", b, "second");
  EXPECT_EQ(pantilt::apps::RequiredFlagsLine(app), "Required: --a");
  EXPECT_NE(app.help().find("Required: --a\n"), std::string::npos) << app.help();
  CLI::App none{"none"};
  pantilt::apps::StandardFlags(none);
  EXPECT_EQ(pantilt::apps::RequiredFlagsLine(none), "Required: none");
}

TEST(OutputFolder, AFailedRunInAnExistingFolderKeepsTheFolderAndItsFiles) {
  const fs::path root = FreshDir("existing");
  fs::create_directories(root);
  std::ofstream(root / "trace.csv") << "an earlier result";
  { OutputFolder out(root); out.Write("trace.csv", "half"); }
  std::ifstream in(root / "trace.csv");
  std::string text;
  std::getline(in, text);
  EXPECT_EQ(text, "an earlier result");
  fs::remove_all(root);
}

TEST(CliLists, RejectEmptyAndRepeatedItems) {
  EXPECT_EQ(pantilt::apps::ParseList("servo,mpc", "--controllers"),
            (std::vector<std::string>{"servo", "mpc"}));
  EXPECT_THROW(pantilt::apps::ParseList("1,,2", "--seeds"), std::exception);
  EXPECT_THROW(pantilt::apps::ParseList("1,2,", "--seeds"), std::exception);
  EXPECT_THROW(pantilt::apps::ParseList("servo,servo", "--controllers"), std::exception);
  EXPECT_THROW(pantilt::apps::ParseListOf("pid", "--controllers", {"servo"}), std::exception);
}

TEST(CliSeeds, AcceptUpTo2To63Minus1AndNothingElse) {
  EXPECT_EQ(pantilt::apps::ParseSeed("9223372036854775807", "--seed"), 9223372036854775807ull);
  for (const char* bad : {"9223372036854775808", "99999999999999999999", "-1", "1.5", "", "1e3"}) {
    EXPECT_THROW(pantilt::apps::ParseSeed(bad, "--seed"), std::exception) << bad;
  }
}

TEST(CliValidators, RefuseNaNInfinityAndOutOfRangeWithShortMessages) {
  auto check = [](const CLI::Validator& v, std::string text) { return v(text); };
  EXPECT_EQ(check(pantilt::apps::PositiveSeconds(), "2.5"), "");
  EXPECT_NE(check(pantilt::apps::PositiveSeconds(), "nan"), "");
  EXPECT_NE(check(pantilt::apps::PositiveSeconds(), "inf"), "");
  EXPECT_NE(check(pantilt::apps::PositiveSeconds(), "0"), "");
  EXPECT_EQ(check(pantilt::apps::SecondsOrZero(), "0"), "");
  EXPECT_NE(check(pantilt::apps::SecondsOrZero(), "-1"), "");
  const std::string range = check(pantilt::apps::FiniteRange(0.0, 1.0), "2");
  EXPECT_EQ(range, "'2' is outside 0 .. 1");
  EXPECT_NE(check(pantilt::apps::IntegerRange(1, 10), "2.5"), "");
}

}  // namespace cli_tests
