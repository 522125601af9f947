#pragma once
// Channel roles (DESIGN.md "Channel roles"): a *condition* (supply voltage, temperature, height,
// time) can cause an effect and can become a model input; a *response* (current, power, rotor
// speed, efficiency) is an outcome of the commands and is never named as a cause, only as the
// mechanism through which a condition acts. Generic over column names: the bench and the flight
// diagnosis use the same roles.
//
// In a log, header comments declare them (any number of lines, later ones win):
//   # roles: vbat=condition, current_a=response
//   # runtime: voltage_v=vbat          the column is the channel the runtime reads under that name
// On the command line: --role NAME=condition|response and --runtime-name COL=NAME (repeatable;
// they override the log).
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace flt::diagnose {

enum class Role { kUndeclared, kCondition, kResponse };
const char* RoleName(Role r);  // "undeclared", "condition", "response"

struct ChannelRoles {
  std::map<std::string, Role> role;                 // declared roles by column name
  std::map<std::string, std::string> runtime_name;  // column -> name the runtime reads it by
  Role of(const std::string& name) const;           // kUndeclared when not declared
};

// Reads every "# roles:" and "# runtime:" comment line of a CSV text into *out (other lines
// are ignored). Errors name source:line:column.
bool ParseRoleComments(std::string_view text, const std::string& source, ChannelRoles* out, std::string* error);
// One "NAME=condition|response" (a --role value) or "COL=NAME" (--runtime-name).
bool ParseRoleOption(const std::string& spec, ChannelRoles* out, std::string* error);
bool ParseRuntimeNameOption(const std::string& spec, ChannelRoles* out, std::string* error);

// The comment bodies (without '#') that declare the roles and runtime names, for a writer:
// "roles: t=condition, vbat=condition" and, when any, "runtime: voltage_v=vbat".
std::vector<std::string> FormatRoleComments(const std::vector<std::pair<std::string, Role>>& roles,
                                            const std::map<std::string, std::string>& runtime_names = {});

// The auxiliary channels the flight runtime and the simulator read by name (sim/flight/flight_sim.cc:
// vbat [V], h_upper and h_lower [m]); an extended model may only use these in flight.
const std::vector<std::string>& RuntimeReadableChannels();
bool RuntimeReadable(const std::string& name);

}  // namespace flt::diagnose

namespace flt::diagnose {
// The same, over comment bodies already split off a table (CsvTable::comments); positions
// count comment lines, not file lines.
bool ParseRoleCommentList(const std::vector<std::string>& comments, const std::string& source, ChannelRoles* out,
                          std::string* error);
// `over` wins where both declare a column.
void MergeRoles(const ChannelRoles& over, ChannelRoles* base);
}  // namespace flt::diagnose
