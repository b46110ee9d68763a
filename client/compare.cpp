// `pbgi compare`: error metrics between two EXRs written by pbgi, for regression checks and the
// accuracy figures of bench/trade.
#include "compare.h"

#include <CLI/CLI.hpp>
#include <algorithm>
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

namespace {

// How many of the worst 8x8 blocks `--diff` outlines: enough to show whether the structured error
// is one spot or a band, few enough to leave the error image readable.
constexpr int kMarkedBlocks = 5;

nlohmann::json block_json(const BlockMetrics& b) {
    return {{"worst", b.worst},
            {"worst_at", {b.worst_x, b.worst_y}},
            {"p90", b.p90},
            {"edge_blocks", b.edge_blocks},
            {"blocks", b.blocks},
            {"edge_worst", b.edge_worst},
            {"edge_worst_at", {b.edge_worst_x, b.edge_worst_y}}};
}

void print_blocks(const BlockMetrics& b) {
    std::printf("block_%-2d worst        %.6g   at (%d, %d), the block's top-left pixel\n", b.size,
                b.worst, b.worst_x, b.worst_y);
    std::printf("block_%-2d p90          %.6g   over %d blocks, mean relative error per block\n",
                b.size, b.p90, b.blocks - b.edge_blocks);
    std::printf("block_%-2d edge_blocks  %d   left out (worst %.6g at (%d, %d))\n", b.size,
                b.edge_blocks, b.edge_worst, b.edge_worst_x, b.edge_worst_y);
}

}  // namespace

int run_compare(const CompareArgs& args) {
    bool image_srgb = false, reference_srgb = false;
    const Image image = read_exr(args.image, &image_srgb);
    const Image reference = read_exr(args.reference, &reference_srgb);
    if (image_srgb != reference_srgb)
        std::fprintf(stderr,
                     "warning: %s is sRGB-encoded and %s is linear; the figures compare "
                     "encoded with linear values (compare two EXRs)\n",
                     image_srgb ? args.image.c_str() : args.reference.c_str(),
                     image_srgb ? args.reference.c_str() : args.image.c_str());
    const ImageMetrics m = compare_images(image, reference);
    const BlockMetrics b8 = block_metrics(image, reference, 8);
    const BlockMetrics b16 = block_metrics(image, reference, 16);
    const int64_t fireflies = count_fireflies(image, reference);
    if (!args.diff.empty()) {
        EncodeOptions enc;
        enc.format = format_from_path(args.diff);
        enc.write_aovs = false;
        Image diff = error_image(image, reference);
        // The colour map has no green: the worst block bright green, the next ones cyan.
        const size_t marked = std::min<size_t>(kMarkedBlocks, b8.ranked.size());
        if (marked > 1)
            outline_blocks(diff, {b8.ranked.begin() + 1, b8.ranked.begin() + marked}, 8,
                           Color(0.0f, 0.6f, 1.0f));
        if (marked > 0) outline_blocks(diff, {b8.ranked.front()}, 8, Color(0.0f, 1.0f, 0.0f));
        write_image(diff, args.diff, enc);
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
        j["block_8"] = block_json(b8);
        j["block_16"] = block_json(b16);
        j["fireflies"] = fireflies;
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
        print_blocks(b8);
        print_blocks(b16);
        std::printf(
            "fireflies            %lld   pixels > 4x their 3x3 median and 2x B, not hot in B\n",
            (long long)fireflies);
        if (over) std::printf("rel_mse exceeds the threshold %.6g\n", args.threshold);
    }
    return (m.nonfinite() > 0 || over) ? 1 : 0;
}

}  // namespace pbgi
