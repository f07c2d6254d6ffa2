#include "rigcal/core/args.h"

#include <cstdio>
#include <cstdlib>

#include "rigcal/core/error.h"

namespace rigcal {

ArgParser::ArgParser(std::string command, std::string positional_usage, std::string description, int min_positional,
                     int max_positional)
    : command_(std::move(command)),
      positional_usage_(std::move(positional_usage)),
      description_(std::move(description)),
      min_pos_(min_positional),
      max_pos_(max_positional) {}

void ArgParser::AddOption(const std::string& name, const std::string& metavar, const std::string& def,
                          const std::string& help, bool required) {
  Opt o;
  o.name = name;
  o.metavar = metavar;
  o.def = def;
  o.help = help;
  o.value = def;
  o.required = required;
  opts_.push_back(o);
}

void ArgParser::AddFlag(const std::string& name, const std::string& help) {
  Opt o;
  o.name = name;
  o.help = help;
  o.flag = true;
  opts_.push_back(o);
}

std::string ArgParser::Help() const {
  std::string s = "usage: rigcal " + command_ + " " + positional_usage_;
  for (const auto& o : opts_) {
    if (o.required) s += " " + o.name + " " + o.metavar;
  }
  s += " [options]\n\n" + description_ + "\n\noptions:\n";
  for (const auto& o : opts_) {
    std::string left = "  " + o.name + (o.flag ? "" : " " + o.metavar);
    if (left.size() < 28) left.resize(28, ' ');
    else left += "\n" + std::string(28, ' ');
    s += left + o.help;
    if (!o.flag) s += o.required ? " (required)" : (o.def.empty() ? "" : " (default: " + o.def + ")");
    s += "\n";
  }
  s += "  --help                    show this help\n";
  return s;
}

const ArgParser::Opt* ArgParser::FindOpt(const std::string& name) const {
  for (const auto& o : opts_)
    if (o.name == name) return &o;
  return nullptr;
}

bool ArgParser::Parse(const std::vector<std::string>& args) {
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a == "--help" || a == "-h") {
      std::printf("%s", Help().c_str());
      exit_code_ = kExitOk;
      return false;
    }
    if (a.size() > 2 && a.rfind("--", 0) == 0) {
      std::string name = a, value;
      bool has_value = false;
      const auto eq = a.find('=');
      if (eq != std::string::npos) {
        name = a.substr(0, eq);
        value = a.substr(eq + 1);
        has_value = true;
      }
      Opt* opt = const_cast<Opt*>(FindOpt(name));
      if (!opt) {
        std::fprintf(stderr, "rigcal %s: command line: unknown option %s\n%s", command_.c_str(), name.c_str(),
                     Help().c_str());
        exit_code_ = kExitBadInput;
        return false;
      }
      if (opt->flag) {
        opt->given = true;
        continue;
      }
      if (!has_value) {
        if (i + 1 >= args.size()) {
          std::fprintf(stderr, "rigcal %s: command line: option %s needs a value (%s)\n", command_.c_str(),
                       name.c_str(), opt->metavar.c_str());
          exit_code_ = kExitBadInput;
          return false;
        }
        value = args[++i];
      }
      opt->value = value;
      opt->given = true;
      continue;
    }
    positional_.push_back(a);
  }
  if (static_cast<int>(positional_.size()) < min_pos_ || static_cast<int>(positional_.size()) > max_pos_) {
    std::fprintf(stderr, "rigcal %s: command line: expected %s\n%s", command_.c_str(), positional_usage_.c_str(),
                 Help().c_str());
    exit_code_ = kExitBadInput;
    return false;
  }
  for (const auto& o : opts_) {
    if (o.required && !o.given) {
      std::fprintf(stderr, "rigcal %s: command line: option %s is required\n", command_.c_str(), o.name.c_str());
      exit_code_ = kExitBadInput;
      return false;
    }
  }
  return true;
}

std::string ArgParser::Get(const std::string& name) const {
  const Opt* o = FindOpt(name);
  return o ? o->value : std::string();
}

bool ArgParser::Flag(const std::string& name) const {
  const Opt* o = FindOpt(name);
  return o && o->given;
}

bool ArgParser::Given(const std::string& name) const {
  const Opt* o = FindOpt(name);
  return o && o->given;
}

double ArgParser::GetDouble(const std::string& name) const {
  const std::string v = Get(name);
  char* end = nullptr;
  const double d = std::strtod(v.c_str(), &end);
  if (v.empty() || *end != '\0') throw InputError("command line", "option " + name, "expected a number, got '" + v + "'");
  return d;
}

int ArgParser::GetInt(const std::string& name) const {
  const std::string v = Get(name);
  char* end = nullptr;
  const long d = std::strtol(v.c_str(), &end, 10);
  if (v.empty() || *end != '\0') throw InputError("command line", "option " + name, "expected an integer, got '" + v + "'");
  return static_cast<int>(d);
}

}  // namespace rigcal
