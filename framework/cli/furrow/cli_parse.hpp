// SPDX-License-Identifier: Apache-2.0
#pragma once
// Every verb's command line is parsed by CLI11 through parse(), so all of them answer --help and
// report a usage error the same way: "furrow VERB: <what, naming the option>", a did-you-mean for
// an unknown option, a pointer to `furrow VERB --help`, exit status 2.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdlib>
#include <functional>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include "furrow/edit_distance.hpp"

namespace furrow::cli {

constexpr int kExitUsage = 2;

// The option of `app` nearest to what was typed ("--name" or "--name=value"), or "" if none is
// close (at most a third of the name's letters wrong).
inline std::string nearest_option(const CLI::App& app, const std::string& typed) {
  const std::string name = typed.substr(0, typed.find('='));
  std::string best;
  std::size_t best_d = std::max<std::size_t>(2, name.size() / 3) + 1;
  for (const CLI::Option* o : app.get_options()) {
    for (const std::string& l : o->get_lnames()) {
      const std::size_t d = edit_distance(name, "--" + l);
      if (d < best_d) {
        best_d = d;
        best = "--" + l;
      }
    }
  }
  return best;
}

// A CLI11 check from a function that returns "" or what is wrong ("expects ..., got 'x'"); CLI11
// puts the option's name in front.
inline CLI::Validator check(std::function<std::string(const std::string&)> fn,
                            std::string desc = "") {
  return CLI::Validator([fn](std::string& v) { return fn(v); }, std::move(desc));
}

// A number > 0 (CLI::PositiveNumber's message prints the largest double in full).
inline CLI::Validator positive() {
  return check([](const std::string& v) -> std::string {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    return !v.empty() && *end == '\0' && x > 0 && x <= 1e300 ? ""
                                                          : "expects a positive number, got '" + v + "'";
  });
}

// "furrow calibrate mono": the app and the subcommands given.
inline std::string full_name(const CLI::App& app) {
  std::string name = app.get_name();
  for (const CLI::App* sub = &app; !sub->get_subcommands().empty();) {
    sub = sub->get_subcommands().front();
    name += " " + sub->get_name();
  }
  return name;
}

inline int usage_error(const CLI::App& app, const std::string& message, std::ostream& err) {
  const std::string name = full_name(app);
  err << name << ": " << message << "\n(see " << name << " --help)\n";
  return kExitUsage;
}

// A verb's parser: its name as the user types it ("furrow eval"), what it does, and the help
// format every verb shares (defaults shown).
class App : public CLI::App {
 public:
  App(const std::string& name, const std::string& description) : CLI::App(description, name) {
    option_defaults()->always_capture_default();
    get_formatter()->column_width(28);
  }
};

// Parses `args` (what follows the verb). Returns nullopt when the verb should run, else its exit
// status: 0 after --help (help on `out`), 2 after a usage error (message on `err`).
// `positional_hint` follows "unexpected argument 'x'" for a verb that takes none.
inline std::optional<int> parse(CLI::App& app, const std::vector<std::string>& args,
                                std::ostream& out, std::ostream& err,
                                const std::string& positional_hint = "") {
  // Unknown options are reported below, with a did-you-mean.
  app.allow_extras();
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) sub->allow_extras();
  // What no option took: an unknown option (with a did-you-mean) or a stray argument. Reported
  // before a missing required option, which is often only its consequence.
  auto extras = [&]() -> std::optional<int> {
    const CLI::App* verb = &app;  // the subcommand given (calibrate mono), whose options are meant
    while (!verb->get_subcommands().empty()) verb = verb->get_subcommands().front();
    for (const std::string& x : app.remaining(true)) {
      if (x.size() > 1 && x[0] == '-') {
        std::string m = "unknown option '" + x + "'";
        const std::string near = nearest_option(*verb, x);
        if (!near.empty()) m += "; did you mean " + near + "?";
        return usage_error(app, m, err);
      }
      return usage_error(app, "unexpected argument '" + x + "'" + positional_hint, err);
    }
    return std::nullopt;
  };
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 pops from the back
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    out << app.help();
    return 0;
  } catch (const CLI::ArgumentMismatch& e) {
    // CLI11 says "--gt: 1 required TEXT missing"; the verbs always said "--gt needs a value".
    std::string m = e.what();
    const auto colon = m.find(':');
    if (colon != std::string::npos && m.find(" required ") != std::string::npos &&
        m.find(" missing") != std::string::npos) {
      m = m.substr(0, colon) + " needs a value";
    }
    return usage_error(app, m, err);
  } catch (const CLI::ParseError& e) {
    if (auto done = extras()) return done;
    // CLI11 writes a check's text after "--name: "; ours read as a sentence ("--x expects ...").
    std::string m = e.what();
    for (const char* verb : {": expects ", ": must ", ": needs "}) {
      const auto colon = m.find(verb);
      if (colon != std::string::npos && m.rfind("-", 0) == 0) m.erase(colon, 1);
    }
    return usage_error(app, m, err);
  }
  return extras();
}

}  // namespace furrow::cli
