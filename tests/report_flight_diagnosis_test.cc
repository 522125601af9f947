// The flight-diagnosis report as the README's tour makes it (the paper's table overflight on the
// plant that sinks, diagnosed against the nominal plant), opened in headless Chromium at the
// width of a laptop screen: every figure drawn, no error, nothing fetched, and readable: no text
// drawn over another (a panel's title on the x label above it), no figure shrunk until its
// labels are too small to read. The screenshot is kept in <build>/test-artifacts/.
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/report_browser.h"
#include "tests/test_util.h"

namespace flt {
namespace {

const std::string kData = std::string(FLOAT_SOURCE_DIR) + "/data/";

TEST(ReportFlightDiagnosis, RendersReadablyWithEveryFigure) {
  if (!test::FileExists(test::kChromium))
    GTEST_SKIP() << "chromium not installed (Debian package chromium; scripts/setup.sh installs it)";
  test::TempDir tmp;
  const std::string log = tmp.file("flight.csv"), html = tmp.file("flight-diagnosis.html");
  auto r = test::RunTool("float-sim", "run table-overflight --controller nlca --plant '" + kData +
                                          "plant-suckdown.json' --no-timing --log-state estimate --log '" + log + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  r = test::RunTool("float-ident", "diagnose-flight '" + log + "' --model '" + kData + "model.json' --plant '" + kData +
                                       "plant.json' --params '" + kData + "vehicle.json' --json '" + tmp.file("f.json") +
                                       "' --report '" + html + "'");
  ASSERT_EQ(r.status, 0) << r.out;
  const std::string page = test::ReadFile(html);
  for (const char* s : {"Findings", "Held-out gain", "Residual wrench against time", "Residual against the named variable",
                        "Flown again"})
    EXPECT_NE(page.find(s), std::string::npos) << s;
  const std::string png = test::ArtifactDir() + "/flight-diagnosis-report.png";
  test::WriteFile(test::ArtifactDir() + "/flight-diagnosis-report.html", page);
  const auto b = test::RenderInChromium(html, png, 1300, 2400);
  ASSERT_TRUE(b.ran) << b.why;
  // Figures: the six residual panels (one figure), at least one per finding, the two flown-again plots.
  test::ExpectDrawnSelfContainedReadable(b, png, -1, 1 + 1 + 2);
}

}  // namespace
}  // namespace flt
