// The cyclo command as a user meets it: help, version, bad usage, exit codes.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <string>

namespace {

struct Output {
  int code;
  std::string out;  // stdout and stderr together
};

Output cyclo(const std::string& args) {
  const std::string cmd = std::string(CYCLO_EXE) + " " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
  int status = pclose(p);
  return {WEXITSTATUS(status), out};
}

}  // namespace

TEST(Cli, VersionNamesCommitCompilerAndFlags) {
  const Output o = cyclo("--version");
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(o.out.find("cyclo 0."), std::string::npos) << o.out;
  EXPECT_NE(o.out.find("commit "), std::string::npos);
  EXPECT_NE(o.out.find("compiler: GNU"), std::string::npos);
  EXPECT_NE(o.out.find("-ffp-contract=off"), std::string::npos);
  EXPECT_NE(o.out.find("Eigen 3."), std::string::npos);
}

TEST(Cli, HelpListsEveryCommand) {
  const Output o = cyclo("--help");
  EXPECT_EQ(o.code, 0);
  for (const char* c :
       {"profile", "simulate", "run", "expand", "status", "repro", "merge", "export", "slurm"})
    EXPECT_NE(o.out.find(c), std::string::npos) << c;
}

TEST(Cli, BadCommandOrOptionIsExit2WithUsage) {
  Output o = cyclo("frobnicate");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("Usage"), std::string::npos) << o.out;
  o = cyclo("profile --no-such-option x.yaml");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("Usage"), std::string::npos) << o.out;
  EXPECT_EQ(cyclo("").code, 2);
  EXPECT_EQ(cyclo("--log-level loud profile x.yaml").code, 2);
}

TEST(Cli, ProfileRefusesBadCaseWithItsPlace) {
  const std::string paper = std::string(CYCLO_SOURCE_DIR) + "/studies/cases/paper.yaml";
  const Output o = cyclo("profile " + paper + " --set profile.point=600");
  EXPECT_EQ(o.code, 2);
  EXPECT_NE(o.out.find("unknown key profile.point — did you mean profile.points?"),
            std::string::npos)
      << o.out;
  EXPECT_EQ(cyclo("profile /nonexistent.yaml").code, 2);
}
