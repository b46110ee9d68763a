#pragma once
/// `pbgi compare A.exr B.exr [--json] [--diff out.png] [--threshold X]`: error metrics of image A
/// against reference B (core/image/metrics.h), as text or JSON, and an optional false-colour
/// error image.
#include <string>

namespace CLI {
class App;
}

namespace pbgi {

/// What `pbgi compare` was asked.
struct CompareArgs {
    std::string image;      ///< A: the image under test
    std::string reference;  ///< B: the reference (relative metrics divide by it)
    std::string diff;       ///< write the false-colour error image here (.png or .exr) if set
    bool json = false;      ///< print one JSON object instead of text
    double threshold = -1;  ///< exit 1 when relMSE exceeds this (negative: never)
};

/// Registers the `compare` subcommand on `app`, parsing into `args`; returns it.
CLI::App* add_compare_command(CLI::App& app, CompareArgs& args);

/// Runs the comparison: prints metrics to stdout. Returns 0, or 1 when the images hold NaN/Inf or
/// relMSE exceeds the threshold. Throws pbgi::Error for unreadable or mismatched images.
int run_compare(const CompareArgs& args);

}  // namespace pbgi
