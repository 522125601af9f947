#pragma once
// Shared by the float-sim subcommands: default data files and loading them.
#include <string>

#include "runtime/control/vehicle_params.h"
#include "runtime/model/model_file.h"

namespace flt::cli {

// data/<name> in the working directory if it exists, else beside the executable's checkout
// (build/bin/../../data/<name>); "" when neither exists.
std::string DefaultDataFile(const std::string& name);

// Loads the model and vehicle parameters (empty path: the default file); false + message.
bool LoadSimInputs(std::string* model_path, std::string* params_path, ModelFile* model,
                   VehicleParams* params, std::string* error);

}  // namespace flt::cli
