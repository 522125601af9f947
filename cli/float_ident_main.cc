// float-ident: bench logging and identification for the FLOAT Drone. The subcommands live in
// cli/ident_*.cc and register themselves.
#include <CLI/CLI.hpp>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{
      "float-ident: from force-bench logs to a trusted wrench model (FLOAT Drone).\n"
      "Typical use:\n"
      "  float-ident simulate-bench -o bench.csv     # or a log from your own bench\n"
      "  float-ident fit bench.csv -o model.json     # pruned second-order fits, R^2 table\n"
      "  float-ident show model.json\n"
      "Units: throttle as a fraction 0..1, deflections in degrees, forces in N, torques in N*m."};
  app.set_version_flag("--version", std::string("float-ident ") + FLOAT_VERSION);
  app.require_subcommand(1);
  flt::cli::SetToolName("float-ident");
  int status = 0;
  for (auto add : flt::cli::CommandRegistry()) add(app, &status);
  CLI11_PARSE(app, argc, argv);
  return status;
}
