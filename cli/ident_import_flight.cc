// float-ident import-flight: other vehicles' flight logs to the flight-log contract.
#include <cstdio>

#include "cli/commands.h"
#include "ident/flightlog/flight_import.h"
#include "ident/io/progress.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

static void AddImportFlightCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("import-flight", "Convert another vehicle's flight log (NanoBench CSV, Crazyflie uSD, PX4 ULog, any CSV) to a flight log");
  cmd->footer(
      "Writes the flight-log contract (DESIGN.md \"Flight log\"): t (s from the first row), x y z and\n"
      "vx vy vz (world, z up), qw qx qy qz (body -> world, scalar first), wx wy wz (body rates, FLU),\n"
      "u_<actuator> (commands 0..1), vbat (V), imu_ax imu_ay imu_az (the IMU's specific force, m/s^2,\n"
      "body FLU) and imu_wx imu_wy imu_wz (the gyro, rad/s). Comments say where each came from, which\n"
      "contract columns the source lacks ('# absent:'), the channels' roles ('# roles:') and the\n"
      "state's latency ('# state latency S s (how)' or '# state latency: unknown (why)').\n"
      "Formats:\n"
      "  nanobench  NanoBench's CSV (Vicon pose, world-frame rates, IMU in g, motor PWM 0-65535)\n"
      "  cfusd      the Crazyflie's uSD binary log (versions 1 and 2, CRC-32 checked); IMU, motors,\n"
      "             and pm.vbat / stateEstimate.* where logged\n"
      "  ulog       PX4 ULog: actuator_motors (else actuator_outputs), vehicle_odometry (else\n"
      "             vehicle_local_position + vehicle_attitude), sensor_combined, battery_status;\n"
      "             NED/FRD converted to z up / FLU\n"
      "  generic    any delimited table: --map SRC=DEST per column (units from the header, e.g.\n"
      "             \"acc_x (g)=imu_ax\"; factors \"pwm/65535=u_m1\"), frames by --world/--body/--rates-world\n"
      "The state latency is estimated, where a log has the state and the IMU, as the lag that aligns\n"
      "the specific force differentiated from the state with the IMU's; --state-latency-s overrides.\n"
      "Errors name file:line:column (text) or file:offset (binary); nothing is written on failure.\n"
      "Examples:\n"
      "  float-ident import-flight nanobench B2_circle_slow_rep1.csv -o flight.csv\n"
      "  float-ident import-flight cfusd log10 -o flight.csv\n"
      "  float-ident import-flight ulog log.ulg -o flight.csv\n"
      "  float-ident import-flight generic log.csv --map \"time (ms)=t\" --map \"acc_z (g)=imu_az\" ... -o flight.csv");
  struct Args {
    std::string format, in, out = "flight.csv", world = "zup", body = "flu";
    flightlog::FlightImportOptions opt;
    double latency = -1;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("format", a->format, "nanobench, cfusd, ulog or generic")
      ->required()
      ->check(CLI::IsMember(flightlog::FlightFormats()));
  cmd->add_option("log", a->in, "the flight log to convert")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "flight log to write (CSV)")->capture_default_str();
  cmd->add_option("--map", a->opt.maps, "generic: SRC=DEST (repeatable)");
  cmd->add_option("--world", a->world, "generic: the source's world frame, zup or ned")
      ->check(CLI::IsMember({"zup", "ned"}))
      ->capture_default_str();
  cmd->add_option("--body", a->body, "generic: the source's body frame, flu or frd")
      ->check(CLI::IsMember({"flu", "frd"}))
      ->capture_default_str();
  cmd->add_flag("--rates-world", a->opt.rates_in_world, "generic: the mapped wx wy wz are world-frame rates (motion capture)");
  cmd->add_option("--pwm-full", a->opt.pwm_full, "nanobench, cfusd: the PWM count that is command 1")->capture_default_str();
  cmd->add_option("--pwm-min", a->opt.pwm_min_us, "ulog actuator_outputs, generic us: pulse of command 0")->capture_default_str();
  cmd->add_option("--pwm-max", a->opt.pwm_max_us, "ulog actuator_outputs, generic us: pulse of command 1")->capture_default_str();
  cmd->add_flag("!--no-align", a->opt.align_onboard,
                "nanobench: keep the onboard columns where the host stamped them (default: moved onto the\n"
                "state's clock by the lag that aligns the IMU with the Vicon state, when the state leads)");
  cmd->add_option("--state-latency-s", a->latency, "how late the state is behind the commands, s (default: as the format or the data say)")
      ->check(CLI::Range(0.0, 1.0));
  cmd->callback([a, status]() {
    const std::string c = "import-flight";
    a->opt.world = a->world == "ned" ? flightlog::WorldFrame::kNed : flightlog::WorldFrame::kZUp;
    a->opt.body = a->body == "frd" ? flightlog::BodyFrame::kFrd : flightlog::BodyFrame::kFlu;
    if (a->latency >= 0) a->opt.state_latency_s = a->latency;
    std::string bytes, err;
    if (!ReadWholeFile(a->in, &bytes, &err)) {
      *status = Fail(c, err);
      return;
    }
    Progress progress(bytes.size() > (32u << 20) ? stderr : nullptr);  // a parse of 32 MB takes ~0.5 s
    a->opt.progress = &progress;
    flightlog::FlightImport res;
    if (!flightlog::ImportFlight(a->format, bytes, a->in, a->opt, &res, &err)) {
      *status = Fail(c, err);
      return;
    }
    for (const auto& line : res.comments) std::printf("%s\n", line.c_str());
    if (!WriteFileAtomically(a->out, FormatCsv(res.log, res.comments), &err)) {
      *status = Fail(c, err);
      return;
    }
    std::printf("wrote %s (%zu rows, %zu columns)\n", a->out.c_str(), res.log.rows(), res.log.names.size());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddImportFlightCommand);

}  // namespace flt::cli
