// float-ident import: thrust-stand exports to the canonical bench log.
#include <cstdio>

#include "cli/commands.h"
#include "ident/import/stand_import.h"
#include "ident/io/bench_log.h"
#include "runtime/io/atomic_file.h"

namespace flt::cli {

static void AddImportCommand(CLI::App& app, int* status) {
  auto* cmd = app.add_subcommand("import", "Convert a thrust-stand export (Tyto/RCbenchmark CSV, ...) to a bench log");
  cmd->footer(
      "Reads the stand's CSV as exported (byte-order mark, CRLF, ',' or ';', trailing separator,\n"
      "units in headers such as \"Thrust (gf)\" or \"ESC signal (us)\", empty servo and text columns).\n"
      "RCbenchmark defaults: Time=t, ESC signal=eta1, Thrust=Fz, Torque=Tz.\n"
      "Bitcraze stand (weight[g],pwm,vbat[V],rpm1..4,v[V],i[A],p[W]; a whole Crazyflie, four motors at\n"
      "one PWM): weight/4=Fz (one rotor's thrust, N), pwm/65535=eta1; vbat kept as vbat (condition, the\n"
      "runtime's vbat), v/i/p as deck_voltage_v (condition), deck_current_a, deck_power_w (responses).\n"
      "--map SRC=DEST adds or replaces one (SRC: header, name, unique prefix, or a sum/difference\n"
      "like \"T_A+T_B=Fz\", each term optionally scaled: \"weight/4=Fz\"). Conversions: PWM us -> throttle (v - pwm_min)/(pwm_max - pwm_min),\n"
      "1000..2000 us -> 0..1 by default; % -> /100; RPM -> /--rpm-full; gf/kgf/lbf/ozf -> N; N*mm,\n"
      "kgf*cm, ozf*in, lbf*in -> N*m; rad -> deg; ms -> s. Every other numeric column is kept as an\n"
      "auxiliary channel (sanitized name + unit, e.g. voltage_v; units listed in a comment line), with\n"
      "its role in a \"# roles:\" comment (voltage, temperature: condition; current, power, speed, RPM,\n"
      "efficiency: response; DESIGN.md \"Channel roles\") and the voltage as the runtime's vbat (\"# runtime:\").\n"
      "The output is re-read as a bench log before it is written, so 'fit' can read it.\n"
      "Examples:\n"
      "  float-ident import rcbenchmark a1_11.csv -o bench.csv\n"
      "  float-ident import bitcraze cf21_stock2.csv -o bench.csv\n"
      "  float-ident import generic tmotor28_data.csv --map RPM=eta1 --map \"T(N)=Fz\" --map \"Q(Nm)=Tz\" --rpm-full 2500");
  struct Args {
    std::string format, in, out = "bench.csv";
    ImportOptions opt;
    bool no_defaults = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("format", a->format,
                  "rcbenchmark (Tyto/RCbenchmark export), bitcraze (Bitcraze's Crazyflie stand) or generic (any delimited table)")
      ->required()
      ->check(CLI::IsMember({"rcbenchmark", "bitcraze", "generic"}));
  cmd->add_option("export", a->in, "the stand's CSV export")->required()->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", a->out, "bench log to write")->capture_default_str();
  cmd->add_option("--map", a->opt.maps, "SRC=DEST mapping (repeatable)");
  cmd->add_flag("--no-defaults", a->no_defaults, "do not apply the format's default mapping");
  cmd->add_option("--pwm-min", a->opt.pwm_min_us, "PWM pulse that means throttle 0, us")->capture_default_str();
  cmd->add_option("--pwm-max", a->opt.pwm_max_us, "PWM pulse that means throttle 1, us")->capture_default_str();
  cmd->add_option("--rpm-full", a->opt.rpm_full, "RPM that counts as throttle 1 when an RPM column maps to eta");
  cmd->callback([a, status]() {
    a->opt.defaults = !a->no_defaults;
    std::string text, err;
    if (!ReadWholeFile(a->in, &text, &err)) {
      *status = Fail("import", err);
      return;
    }
    ImportResult res;
    if (!ImportStandExport(text, a->in, a->opt, &res, &err)) {
      *status = Fail("import", err);
      return;
    }
    if (a->format == "rcbenchmark" && res.format != "rcbenchmark")
      std::printf("note: %s does not look like an RCbenchmark export (no 'ESC signal' and 'Thrust'); mapped as given\n",
                  a->in.c_str());
    if (a->format == "bitcraze" && res.format != "bitcraze")
      std::printf("note: %s does not look like a Bitcraze stand log (no 'weight', 'pwm' and 'vbat'); mapped as given\n",
                  a->in.c_str());
    const std::string csv = FormatCsv(res.log, res.comments);
    CsvTable check;
    if (!ParseBenchLog(csv, a->out, &check, &err)) {
      *status = Fail("import", "the converted log is not a valid bench log: " + err);
      return;
    }
    for (const auto& c : res.comments) std::printf("%s\n", c.c_str());
    if (!WriteFileAtomically(a->out, csv, &err)) {
      *status = Fail("import", err);
      return;
    }
    std::printf("wrote %s (%zu rows, %zu columns)\n", a->out.c_str(), res.log.rows(), res.log.names.size());
    *status = 0;
  });
}
FLT_REGISTER_COMMAND(AddImportCommand);

}  // namespace flt::cli
