// float-sim: the FLOAT Drone flying the paper's experiments in simulation. Subcommands live
// in cli/float-sim/*.cc and register themselves (cli/commands.h).
#include <CLI/CLI.hpp>

#include "cli/commands.h"

int main(int argc, char** argv) {
  CLI::App app{
      "float-sim: 6-DoF flight simulation of the FLOAT Drone with the geometric L1 controller.\n"
      "The truth plant is the bench simulator's physical aero model plus motor lag, servo rate\n"
      "limits, battery sag, ground effect, sensor noise and estimator latency; the controller\n"
      "allocates with the identified model (the chain bench -> fit -> fly).\n"
      "Typical use:\n"
      "  float-sim run 8-shape --controller proposed --json out.json --log flight.csv\n"
      "  float-sim table                 # every scenario x controller, next to the paper\n"
      "Controllers: lca, l1-lca, nlca, proposed. Units: m, s, deg, N, N*m."};
  app.set_version_flag("--version", std::string("float-sim ") + FLOAT_VERSION);
  app.require_subcommand(1);
  flt::cli::SetToolName("float-sim");
  int status = 0;
  for (auto add : flt::cli::CommandRegistry()) add(app, &status);
  CLI11_PARSE(app, argc, argv);
  return status;
}
