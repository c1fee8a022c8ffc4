// SPDX-License-Identifier: Apache-2.0
// `plumb report`: CALIB.json + OBS.csv (+ RIG.yaml) -> one self-contained HTML file. Checks the
// inputs with the project's readers, then runs the Python report generator (tools/report/).
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>
#include <vector>

#include "daemon/live_page_report.h"
#include "solver/io/calibration_json.h"
#include "solver/io/rig_yaml.h"
#include "tools/cli.h"

#ifndef PLUMB_REPORT_PYTHON
#define PLUMB_REPORT_PYTHON ""
#endif
#ifndef PLUMB_REPORT_SOURCE_DIR
#define PLUMB_REPORT_SOURCE_DIR ""
#endif

namespace plumb {
namespace {

constexpr const char* kPackage = "plumb_report";

std::string Description() {
  return std::string(
             "plumb report CALIB.json --observations OBS.csv [--rig RIG.yaml] --out report.html\n"
             "\n"
             "Writes one self-contained HTML file (plots embedded, no external assets; it opens\n"
             "offline): the verdict, per camera the coverage heat map, residual vectors and\n"
             "histogram, rms, intrinsics with standard deviations and the distortion curve; the\n"
             "rig from the top and the side; outliers; warnings; the bead-spacing error histogram\n"
             "(needs --rig); the suggested hangings. Residuals are those of the beads "
             "triangulated\n"
             "from the calibrated cameras. A CALIB.json whose cameras or image sizes do not match\n"
             "OBS.csv (or RIG.yaml) is refused.\n\n"
             "The generator is Python with matplotlib: $PLUMB_PYTHON, else the configured ") +
         (PLUMB_REPORT_PYTHON[0] != '\0' ? PLUMB_REPORT_PYTHON : "(none)") +
         ", else\npython3; its package from $PLUMB_REPORT_DIR, the installed share/plumb/python "
         "or the\nsource tree.";
}

// Runs `python -m plumb_report args...` with `package_dir` first on PYTHONPATH; its exit code.
int RunGenerator(const std::string& python, const std::string& package_dir,
                 const std::vector<std::string>& args) {
  std::vector<std::string> argv_text = {python, "-m", kPackage};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  argv.reserve(argv_text.size() + 1);
  for (std::string& a : argv_text) {
    argv.push_back(a.data());
  }
  argv.push_back(nullptr);
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    std::fprintf(stderr, "plumb report: cannot start %s: %s\n", python.c_str(),
                 std::strerror(errno));
    return 1;
  }
  if (pid == 0) {
    const char* old = std::getenv("PYTHONPATH");
    const std::string path = package_dir + (old != nullptr && *old ? ":" + std::string(old) : "");
    ::setenv("PYTHONPATH", path.c_str(), 1);
    ::execvp(argv[0], argv.data());
    std::fprintf(stderr,
                 "plumb report: cannot run the Python '%s' (%s): run tools/setup.sh, or set "
                 "PLUMB_PYTHON to a Python with matplotlib, numpy and PyYAML\n",
                 python.c_str(), std::strerror(errno));
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      std::fprintf(stderr, "plumb report: waitpid: %s\n", std::strerror(errno));
      return 1;
    }
  }
  if (WIFEXITED(status)) {
    const int code = WEXITSTATUS(status);
    return code == 0 ? 0 : (code == 2 ? 2 : 1);
  }
  std::fprintf(stderr, "plumb report: the generator (%s) was killed by signal %d\n", python.c_str(),
               WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  return 1;
}

int RunReport(const std::vector<std::string>& args) {
  cli::Parser parser("report", Description(),
                     "exit status: 0 written, 1 bad or mismatched input, missing Python or write "
                     "failure, 2 usage");
  std::string calib_path;
  std::string observations_path;
  std::string rig_path;
  std::string out;
  CLI::App& app = parser.app();
  app.add_option("calib", calib_path, "CALIB.json (plumb solve, plumbd)")->required();
  app.add_option("--observations", observations_path, "OBS.csv or an observation log")->required();
  app.add_option("--rig", rig_path, "RIG.yaml (for the bead-spacing errors)");
  app.add_option("--out", out, "the HTML file to write")->required();
  if (std::optional<int> code = parser.Parse(args)) return *code;
  // The project's readers give the key path of a malformed CALIB.json or RIG.yaml.
  StatusOr<Calibration> calibration = ReadCalibrationJson(calib_path);
  if (!calibration.ok()) {
    std::fprintf(stderr, "plumb report: %s\n", calibration.status().message().c_str());
    return 1;
  }
  std::vector<std::string> generator_args = {calib_path, "--observations", observations_path,
                                             "--out", out};
  if (!rig_path.empty()) {
    StatusOr<Rig> rig = ReadRigYaml(rig_path);
    if (!rig.ok()) {
      std::fprintf(stderr, "plumb report: %s\n", rig.status().message().c_str());
      return 1;
    }
    generator_args.insert(generator_args.end(), {"--rig", rig_path});
  }
  // The generator plumbd runs after a solve, found the same way (no config: the environment,
  // the installed package, the source tree).
  const plumbd::ReportGenerator generator = plumbd::FindReportGenerator(plumbd::ReportConfig{});
  if (generator.package_dir.empty()) {
    std::fprintf(stderr,
                 "plumb report: the report generator (Python package %s) is neither installed "
                 "next to this binary (../share/plumb/python) nor in the source tree %s; set "
                 "PLUMB_REPORT_DIR\n",
                 kPackage, PLUMB_REPORT_SOURCE_DIR);
    return 1;
  }
  return RunGenerator(generator.python, generator.package_dir, generator_args);
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("report", "CALIB.json + OBS.csv -> a self-contained HTML report",
                  plumb::RunReport);
