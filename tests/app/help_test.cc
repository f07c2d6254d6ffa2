// Command-line help of the real rigcal executable: every command listed by `rigcal --help` answers
// `--help` (exit 0) with its options; every option its help lists is accepted by its parser; every option its
// source reads is listed; an unknown option gives exit status 2; `--version` prints a version.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace {

struct Outcome {
  int status = -1;
  std::string out;  // stdout + stderr
};

Outcome Rigcal(const std::string& args) {
  Outcome r;
  FILE* p = popen((std::string(RIGCAL_BINARY) + " " + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

// Command names of `rigcal --help`: the indented lines after "commands:" up to the first blank line.
std::vector<std::string> Commands() {
  const Outcome r = Rigcal("--help");
  std::vector<std::string> names;
  std::istringstream in(r.out);
  std::string line;
  bool in_list = false;
  while (std::getline(in, line)) {
    if (line == "commands:") {
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    if (line.empty()) break;
    std::smatch m;
    if (std::regex_match(line, m, std::regex(R"(  ([a-z][a-z0-9-]*) .*)"))) names.push_back(m[1]);
  }
  return names;
}

struct OptionLine {
  std::string name, metavar, text;
};

// The option lines of a command's help ("  --name METAVAR   text"), --help excluded.
std::vector<OptionLine> Options(const std::string& help) {
  std::vector<OptionLine> opts;
  std::istringstream in(help);
  std::string line;
  bool in_opts = false;
  while (std::getline(in, line)) {
    if (line == "options:") {
      in_opts = true;
      continue;
    }
    std::smatch m;
    if (in_opts && std::regex_match(line, m, std::regex(R"(  (--[a-z0-9-]+)( [A-Z][A-Z0-9_]*)?\s*(.*))")) &&
        m[1] != "--help")
      opts.push_back({m[1], m[2].str().empty() ? "" : m[2].str().substr(1), m[3]});
  }
  return opts;
}

TEST(Help, TopLevelHelpListsTheCommands) {
  const Outcome r = Rigcal("--help");
  EXPECT_EQ(r.status, 0) << r.out;
  const std::vector<std::string> c = Commands();
  const std::set<std::string> s(c.begin(), c.end());
  for (const char* expected : {"simulate", "validate", "solve", "stepwise", "compare", "export", "report"})
    EXPECT_TRUE(s.count(expected)) << expected << " missing from\n" << r.out;
}

TEST(Help, EveryCommandHelpListsOptionsItsParserAccepts) {
  for (const std::string& cmd : Commands()) {
    const Outcome r = Rigcal(cmd + " --help");
    EXPECT_EQ(r.status, 0) << cmd << ":\n" << r.out;
    EXPECT_EQ(r.out.rfind("usage: rigcal " + cmd, 0), 0u) << cmd << ":\n" << r.out;
    EXPECT_NE(r.out.find("options:"), std::string::npos) << cmd;
    EXPECT_NE(r.out.find("--help"), std::string::npos) << cmd;
    // Each listed option is known to the parser: `cmd --opt [VALUE] --help` still prints the help (an unknown
    // option would stop with exit status 2 before --help is reached).
    for (const OptionLine& o : Options(r.out)) {
      const Outcome h = Rigcal(cmd + " " + o.name + (o.metavar.empty() ? "" : " x") + " --help");
      EXPECT_EQ(h.status, 0) << cmd << " " << o.name << ":\n" << h.out;
    }
  }
}

TEST(Help, EveryOptionACommandReadsIsInItsHelp) {
  const std::regex literal(R"re("(--[a-z][a-z0-9-]*)")re");
  int checked = 0;
  for (const std::string& cmd : Commands()) {
    std::string file = cmd;  // export-dataset -> cmd_export_dataset.cc
    std::replace(file.begin(), file.end(), '-', '_');
    const std::string src = std::string(RIGCAL_SOURCE_DIR) + "/src/app/cmd_" + file + ".cc";
    std::ifstream in(src);
    EXPECT_TRUE(in.good()) << "no source " << src << " for the command " << cmd;
    if (!in) continue;
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string code = ss.str();
    std::set<std::string> listed;
    const Outcome r = Rigcal(cmd + " --help");
    for (const OptionLine& o : Options(r.out)) listed.insert(o.name);
    for (auto it = std::sregex_iterator(code.begin(), code.end(), literal); it != std::sregex_iterator(); ++it) {
      const std::string opt = (*it)[1];
      if (opt == "--help") continue;
      EXPECT_TRUE(listed.count(opt)) << src << " uses " << opt << " but `rigcal " << cmd << " --help` lacks it";
      ++checked;
    }
  }
  EXPECT_GT(checked, 10);  // the scan found the options of the commands
}

TEST(Help, OptionsWithAValueShowTheirDefaultInExportAndReport) {
  for (const std::string cmd : {"export", "report"}) {
    const Outcome r = Rigcal(cmd + " --help");
    const std::vector<OptionLine> opts = Options(r.out);
    EXPECT_GE(opts.size(), 2u) << cmd;
    for (const OptionLine& o : opts) {
      if (o.metavar.empty()) continue;  // a flag
      EXPECT_TRUE(o.text.find("(default: ") != std::string::npos || o.text.find("(required)") != std::string::npos)
          << cmd << " " << o.name << ": " << o.text;
    }
  }
}

TEST(Help, UnknownOptionOrCommandGivesExitTwo) {
  for (const std::string& cmd : Commands()) {
    const Outcome r = Rigcal(cmd + " --no-such-option-xyz");
    EXPECT_EQ(r.status, 2) << cmd << ":\n" << r.out;
    EXPECT_NE(r.out.find("--no-such-option-xyz"), std::string::npos) << cmd << ":\n" << r.out;
  }
  EXPECT_EQ(Rigcal("no-such-command").status, 2);
  EXPECT_EQ(Rigcal("").status, 2);
}

TEST(Help, VersionPrintsAVersion) {
  const Outcome r = Rigcal("--version");
  EXPECT_EQ(r.status, 0);
  EXPECT_TRUE(std::regex_search(r.out, std::regex(R"(^rigcal [0-9]+\.[0-9]+\.[0-9]+)"))) << r.out;
}

}  // namespace
