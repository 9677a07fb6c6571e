// ffit: the command-line tool (INTERFACE.md). A thin layer over the library: parse the flags
// (Boost.Program_options), check every output and number before any work, call the library,
// write the JSON report (nlohmann-json).
// Exit status: 0 done, 1 the work ran but failed, 2 bad usage or bad input, 130 interrupted.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/distance/compare.h"
#include "ffit/distance/distance.h"
#include "ffit/distance/engine.h"
#include "ffit/extend/deform.h"
#include "ffit/extend/plot.h"
#include "ffit/extend/sweep.h"
#include "ffit/extend/track.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/error.h"
#include "ffit/kernel/frame.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/numeric.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/roi.h"
#include "ffit/kernel/stop.h"
#include "ffit/templates/kind.h"
#include "ffit/templates/shapes.h"
#include "ffit/version.h"
#include "fit_report.h"

#include "tool.h"

using namespace ffit::tool;

namespace {

const char* const usage_text =
    "usage: ffit COMMAND [ARGS]\n"
    "\n"
    "commands:\n"
    "  distance A B [--roi ...] [--json FILE]\n"
    "      mean directed Hausdorff distances both ways, Hausdorff distance, sigma of A to B\n"
    "  fit INPUT --template TYPE [--roi ...] [--json FILE] [--mesh FILE.ply]\n"
    "      [--distances FILE.ply] [--direction reverse|forward] [--base B] [--max-iterations N]\n"
    "      fit one template to the region from an automatic start\n"
    "  recognize INPUT [--roi ...] [--types TYPE,...] [--base B] [--json FILE] [--mesh FILE.ply]\n"
    "      fit every type and report the feature the region holds (or none)\n"
    "  extend INPUT --template tube|ridge --start X,Y,Z [--direction DX,DY,DZ] [--estimator linear|bspline]\n"
    "      [--gate G] [--step S] [--max-steps N] [--roi ...] [--json FILE] [--steps-csv FILE] [--mesh FILE.ply]\n"
    "      [--plot FILE.svg] [--no-branches]\n"
    "      track a tube (with its branches: the whole tree) or a ridge from a start point (the paper's\n"
    "      extendable template)\n"
    "  deform INPUT --fit FIT.json (--scale NAME=FACTOR | --wave A,L | --straighten)... --out FILE [--json FILE]\n"
    "      edit the scan through the fitted template's parameters (edits compose in the order given)\n"
    "  sample MESH --out FILE [--points N] [--noise S] [--outliers F] [--seed K]\n"
    "      a synthetic scan: points drawn by area over a mesh, with seeded noise and outliers\n"
    "\n"
    "Every command takes --threads N and --max-points N. Run 'ffit COMMAND --help' for the flags of a command.\n"
    "TYPE is a template type fitted in a region: ";

} // namespace

// Ctrl-C (SIGINT) or SIGTERM: the work stops at its next step and nothing is written (exit 130);
// a second signal ends the process at once (still without touching any output's target). The
// handler interrupts system calls (no SA_RESTART), so that a read from a pipe without a writer
// stops too.
extern "C" void on_stop_signal(int) {
  ffit::request_stop();
  struct sigaction plain {};
  plain.sa_handler = SIG_DFL;
  sigaction(SIGINT, &plain, nullptr);
  sigaction(SIGTERM, &plain, nullptr);
}

int main(int argc, char** argv) {
  struct sigaction stop {};
  stop.sa_handler = on_stop_signal;
  sigemptyset(&stop.sa_mask);
  stop.sa_flags = 0; // no SA_RESTART
  sigaction(SIGINT, &stop, nullptr);
  sigaction(SIGTERM, &stop, nullptr);
  // a closed pipe or a file over the size limit is a failed write (with its reason), not a
  // silent death that leaves a temporary file behind
  std::signal(SIGPIPE, SIG_IGN);
  std::signal(SIGXFSZ, SIG_IGN);
#if defined(__GLIBC__)
  // A fit allocates and frees buffers of a megabyte or so many times (Jacobians, meshes, trees):
  // glibc gave each back to the kernel and faulted its pages in again at the next one (on the
  // 8,000-point XYZ scan 4,200 page faults, 1,800 like this, 7% of the process's time). The tool is
  // its own process: what it frees stays with it.
  // (32 MiB: glibc up to 2.34 refuses more on 64 bits; without it the trim threshold alone would
  // freeze the mmap threshold at its 128 KiB start, worse than glibc's own adjustment)
  if (mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1) mallopt(M_TRIM_THRESHOLD, 256 << 20);
#endif
  if (argc < 2) {
    std::cerr << "ffit: error: no command given (usage: ffit COMMAND [ARGS]; 'ffit --help' lists the commands)\n";
    return exit_bad_input;
  }
  const std::string command = argv[1];
  const auto interrupted = [&] {
    std::cerr << "ffit " << command << ": interrupted; no output written\n";
    return exit_interrupted;
  };
  try {
    int status = -1;
    if (command == "--help" || command == "-h" || command == "help") {
      std::cout << usage_text << region_type_names(", ") << ".\n";
      status = exit_ok;
    } else if (command == "--version") {
      std::cout << "ffit " << FFIT_VERSION_STRING << "\n";
      status = exit_ok;
    } else if (command == "distance") { // the command's own flags start after its name
      status = run_distance(argc - 1, argv + 1);
    } else if (command == "sample") {
      status = run_sample(argc - 1, argv + 1);
    } else if (command == "fit") {
      status = run_fit(argc - 1, argv + 1);
    } else if (command == "recognize") {
      status = run_recognize(argc - 1, argv + 1);
    } else if (command == "detect") {
      status = run_detect(argc - 1, argv + 1);
    } else if (command == "extend") {
      status = run_extend(argc - 1, argv + 1);
    } else if (command == "deform") {
      status = run_deform(argc - 1, argv + 1);
    } else {
      std::cerr << "ffit: error: unknown command '" << ffit::one_line(command) << "' (try 'ffit --help')\n";
      return exit_bad_input;
    }
    // what went to std::cout (--help, --version) must have arrived (reports are written and checked by OutputFiles)
    std::cout.flush();
    if (!std::cout) {
      std::cerr << "ffit " << ffit::one_line(command) << ": error: stdout: writing failed\n";
      return exit_failed;
    }
    return status;
  } catch (const ffit::Interrupted&) {
    return interrupted();
  } catch (const po::error& e) {
    std::cerr << "ffit " << command << ": error: " << ffit::one_line(e.what()) << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidInput& e) {
    if (ffit::stop_requested()) return interrupted(); // a read cut short by the signal
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::InvalidArgument& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_bad_input;
  } catch (const ffit::IOError& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_failed;
  } catch (const Overflow& e) {
    std::cerr << "ffit " << command << ": error: " << e.what() << "\n";
    return exit_failed;
  } catch (const std::exception& e) {
    if (ffit::stop_requested()) return interrupted();
    std::cerr << "ffit " << command << ": internal error: " << ffit::one_line(e.what()) << "\n";
    return exit_failed;
  }
}
