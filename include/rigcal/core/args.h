// Command-line options of one subcommand, with help text and defaults.
//
//   ArgParser p("solve", "problem.yaml", "Jointly calibrates ...");
//   p.AddOption("--config", "FILE", "configs/joint.yaml", "solver configuration");
//   p.AddFlag("--quiet", "no progress output");
//   if (!p.Parse(args)) return p.exit_code();   // --help printed, or bad usage
//   p.Get("--config"); p.Flag("--quiet"); p.positional();
#pragma once

#include <string>
#include <vector>

namespace rigcal {

class ArgParser {
 public:
  ArgParser(std::string command, std::string positional_usage, std::string description, int min_positional = 1,
            int max_positional = 1);
  void AddOption(const std::string& name, const std::string& metavar, const std::string& def,
                 const std::string& help, bool required = false);
  void AddFlag(const std::string& name, const std::string& help);

  // false: stop with exit_code() (0 after --help, 2 after a usage error, message printed).
  bool Parse(const std::vector<std::string>& args);
  int exit_code() const { return exit_code_; }

  std::string Get(const std::string& name) const;
  double GetDouble(const std::string& name) const;  // InputError "command line" on a bad number
  int GetInt(const std::string& name) const;
  bool Flag(const std::string& name) const;
  bool Given(const std::string& name) const;
  const std::vector<std::string>& positional() const { return positional_; }
  std::string Help() const;

 private:
  struct Opt {
    std::string name, metavar, def, help, value;
    bool flag = false, required = false, given = false;
  };
  const Opt* FindOpt(const std::string& name) const;
  std::string command_, positional_usage_, description_;
  int min_pos_, max_pos_;
  std::vector<Opt> opts_;
  std::vector<std::string> positional_;
  int exit_code_ = 0;
};

}  // namespace rigcal
