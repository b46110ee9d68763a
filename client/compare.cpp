// `pbgi compare`: error metrics between two EXRs written by pbgi, for regression checks and the
// accuracy figures of bench/trade.
#include "compare.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "image/image.h"
#include "image/metrics.h"

namespace pbgi {

CLI::App* add_compare_command(CLI::App& app, CompareArgs& args) {
    CLI::App* cmd = app.add_subcommand(
        "compare", "error metrics of image A against reference B (RMSE, relMSE, ...)");
    cmd->add_option("image", args.image, "image under test (.exr)")->required();
    cmd->add_option("reference", args.reference, "reference image (.exr)")->required();
    cmd->add_flag("--json", args.json, "print the metrics as one JSON object");
    cmd->add_option("--diff", args.diff, "write a false-colour relative-error image (.png/.exr)");
    cmd->add_option("--threshold", args.threshold,
                    "exit with status 1 when relMSE exceeds this value");
    return cmd;
}

int run_compare(const CompareArgs& args) {
    const Image image = read_exr(args.image);
    const Image reference = read_exr(args.reference);
    const ImageMetrics m = compare_images(image, reference);
    if (!args.diff.empty()) {
        EncodeOptions enc;
        enc.format = format_from_path(args.diff);
        enc.write_aovs = false;
        write_image(error_image(image, reference), args.diff, enc);
    }
    const bool over = args.threshold >= 0.0 && m.rel_mse > args.threshold;
    if (args.json) {
        nlohmann::json j;
        j["image"] = args.image;
        j["reference"] = args.reference;
        j["width"] = m.width;
        j["height"] = m.height;
        j["values"] = m.values;
        j["rmse"] = m.rmse;
        j["rel_mse"] = m.rel_mse;
        j["mean_abs_rel_error"] = m.mean_abs_rel_error;
        j["max_abs_error"] = m.max_abs_error;
        j["max_error_pixel"] = {m.max_x, m.max_y};
        j["mean_image"] = m.mean_image;
        j["mean_reference"] = m.mean_reference;
        j["nan"] = {{"image", m.nan_image}, {"reference", m.nan_reference}};
        j["inf"] = {{"image", m.inf_image}, {"reference", m.inf_reference}};
        if (args.threshold >= 0.0) j["threshold_exceeded"] = over;
        std::printf("%s\n", j.dump(2).c_str());
    } else {
        std::printf("image      %s (%dx%d)\n", args.image.c_str(), m.width, m.height);
        std::printf("reference  %s\n", args.reference.c_str());
        std::printf("rmse                 %.6g\n", m.rmse);
        std::printf("rel_mse              %.6g   mean (a-b)^2 / (b^2 + 0.01)\n", m.rel_mse);
        std::printf("mean_abs_rel_error   %.6g   mean |a-b| / (|b| + 0.01)\n",
                    m.mean_abs_rel_error);
        std::printf("max_abs_error        %.6g   at pixel (%d, %d)\n", m.max_abs_error, m.max_x,
                    m.max_y);
        std::printf("mean                 %.6g vs %.6g\n", m.mean_image, m.mean_reference);
        std::printf("nan                  %lld vs %lld\n", (long long)m.nan_image,
                    (long long)m.nan_reference);
        std::printf("inf                  %lld vs %lld\n", (long long)m.inf_image,
                    (long long)m.inf_reference);
        if (over) std::printf("rel_mse exceeds the threshold %.6g\n", args.threshold);
    }
    return (m.nonfinite() > 0 || over) ? 1 : 0;
}

}  // namespace pbgi
