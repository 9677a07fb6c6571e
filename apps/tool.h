// The command-line tool's shared parts (INTERFACE.md): its exit statuses, its flags common to every
// command, its checks of outputs before any work, and what the commands' reports share. Each
// command has its file (apps/NAME.cpp): it reads its flags, calls the library and writes its
// outputs.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <boost/program_options.hpp>
#include <nlohmann/json.hpp>

#include "ffit/distance/engine.h"
#include "ffit/fitting/fit.h"
#include "ffit/kernel/io.h"
#include "ffit/kernel/parallel.h"
#include "ffit/kernel/types.h"
#include "ffit/templates/templates.h"

namespace ffit::tool {

namespace po = boost::program_options;
using nlohmann::json;

constexpr int exit_ok = 0;
constexpr int exit_failed = 1;
constexpr int exit_bad_input = 2;
constexpr int exit_interrupted = 130; // 128 + SIGINT, as shells report it

// The bounds every count flag is checked against before any work.
constexpr long long max_threads = 1024;
constexpr long long max_iterations_limit = 100000;

// A number of a result that is not finite: an overflow somewhere, never written as null.
using ffit::Overflow;

// Refuses a report holding a number that is not finite (JSON would write it as null).
using ffit::check_finite;

// A command's outputs, written together at its end (all or none, OutputFiles): the report to
// --json FILE, or to stdout for "-" (the default), among them.
class Outputs {
 public:
  ffit::OutputFiles& files() { return files_; }
  void report(const json& report, const std::string& target) {
    check_finite(report, "");
    // file names that are not UTF-8 are written with U+FFFD rather than failing the run
    ffit::write_text_file(files_, target.empty() ? "-" : target,
                          report.dump(2, ' ', false, json::error_handler_t::replace) + "\n");
  }
  void commit() { files_.commit(); }

 private:
  ffit::OutputFiles files_;
};

// An output flag: its name and the path given ('-': standard output).
struct OutputFlag {
  std::string flag, path;
};

// Refuses, before any work, an output that cannot be written where it names (resolve_output),
// two outputs to one target, and an output over an input.
void check_paths(const std::vector<std::pair<std::string, std::string>>& inputs,
                 const std::vector<OutputFlag>& outputs);

// The thread limit of --threads, and the reading options of --max-points (apply_common_flags).
extern std::unique_ptr<ffit::ThreadLimit> thread_limit;
extern ffit::ReadOptions read_options;

// Adds --threads and --max-points.
void add_common_flags(po::options_description& flags);
// A whole number flag within [lo, hi].
long long bounded(const po::variables_map& vm, const std::string& flag, long long lo, long long hi);
// --engine on the commands that measure distances: cgal (the default) or embree where built.
void add_engine_flag(po::options_description& flags);
ffit::Engine engine_of(const po::variables_map& vm);
// Checks every number flag and sets the thread limit and the reading options.
void apply_common_flags(const po::variables_map& vm);
// Parses a command's flags; returns false if --help was asked (and printed). `operands` are the
// positional operands that must be there (their flag names and what the usage calls them).
bool parse(const std::string& command, int argc, char** argv, po::options_description& flags,
           const po::positional_options_description& positional, po::variables_map& vm, const std::string& synopsis,
           const std::vector<std::pair<std::string, std::string>>& operands, po::parsed_options* parsed_out = nullptr);

// An input's file, counts and kind, as the reports give it.
json describe(const std::string& path, const ffit::Geometry& g);
// The whole input as read (before --roi), with its fingerprint: `deform` checks a report against it.
json input_json(const std::string& path, const ffit::Geometry& g);
// "1 step", "3 steps"
std::string plural(std::size_t n, const std::string& what);

// --base: auto (none: chosen by the criterion) or a base's name.
std::optional<ffit::BaseType> base_option(const std::string& name);
// A fit's region as the reports give it (with its sampling, for a mesh's).
json region_json(const std::string& path, const ffit::Region& region, const ffit::RegionSampling* how = nullptr);
// The region of the input that --roi selects (the whole input without it).
ffit::Geometry select(const ffit::Geometry& input, const std::string& path, const std::string& roi_text);
// Says on stderr which of the input's points the region left out (detached, thinned).
void say_left_out(const ffit::Region& region);
// The region a fit sees: a point set's points, a mesh's surface sampled by area with the surface
// cut to the region for its distances (`region_of`, `prepare_region`); `samples` receives the points.
ffit::Region fit_region(const ffit::Geometry& input, const std::string& path, const std::string& roi_text,
                        ffit::Engine engine, ffit::RegionSampling& how, ffit::Geometry& samples);
// The types fitted in a region, apart by `separator`: "bump,ridge,hole,step".
std::string region_type_names(const char* separator = ",");
// --types: names apart by commas, each a type fitted in a region, none twice.
std::vector<ffit::TemplateType> parse_types(const std::string& list);
// The fitted T^I and T^O as one mesh, with a vertex property `part` (0 for T^I, 1 for T^O).
void write_template_mesh(ffit::OutputFiles& files, const std::string& path, const ffit::FeatureTemplate& t, int density,
                         const ffit::Geometry& region);
// The region's points with their exact distance to the fitted T^I (a heat map).
void write_distances(ffit::OutputFiles& files, const std::string& path, const ffit::Geometry& region,
                     const ffit::FeatureTemplate& t, int density, ffit::Engine engine);

// `count` comma-separated finite numbers (`form` says how they are written, "X,Y,Z").
std::vector<double> parse_numbers(const std::string& text, const std::string& flag, std::size_t count,
                                  const std::string& form);
// "X,Y,Z" as a vector.
ffit::Vec3 parse_vec3(const std::string& text, const std::string& flag);

// The commands: each parses its flags from argv[1...] (argv[0] is its name).
int run_distance(int argc, char** argv);
int run_fit(int argc, char** argv);
int run_recognize(int argc, char** argv);
int run_detect(int argc, char** argv);
int run_extend(int argc, char** argv);
int run_deform(int argc, char** argv);
int run_sample(int argc, char** argv);

} // namespace ffit::tool
