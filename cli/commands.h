#pragma once
// Subcommand registry shared by the executables in cli/. A command file defines
//   static void AddFoo(CLI::App& app, int* status) { ... }
//   FLT_REGISTER_COMMAND(AddFoo);
// Its callback runs the job and stores the exit status in *status (0 = success). Errors go to
// stderr as "<tool> <command>: <message>", and no output file is left behind on failure.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

namespace flt::cli {

using CommandAdder = void (*)(CLI::App& app, int* status);
std::vector<CommandAdder>& CommandRegistry();
struct CommandRegistrar {
  explicit CommandRegistrar(CommandAdder f) { CommandRegistry().push_back(f); }
};
#define FLT_REGISTER_COMMAND(fn) static ::flt::cli::CommandRegistrar fn##_registrar(fn)

// The tool's name for messages ("float-ident", "float-sim").
void SetToolName(const std::string& name);
// Prints "<tool> <cmd>: <msg>" to stderr and returns 1.
int Fail(const std::string& cmd, const std::string& msg);

}  // namespace flt::cli
