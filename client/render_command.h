#pragma once
/// `pbgi render SCENE -o OUT`: loads, renders and writes an image locally, with progress on
/// stderr and optional stats JSON.
#include "render_options.h"

namespace pbgi {

/// What `pbgi render` was asked: the shared options plus the thread count.
struct RenderCommandArgs {
    RenderOptions options;
    int threads = 0;        ///< 0 = all cores
    std::string cache_dir;  ///< lit-cloud files shared with other processes (farm_cache.h)
};

/// Registers the `render` subcommand on `app`, parsing into `args`; returns it.
CLI::App* add_render_command(CLI::App& app, RenderCommandArgs& args);

/// Renders; returns 0. Throws pbgi::Error for bad input, before any work where it can.
int run_render(const RenderCommandArgs& args);

}  // namespace pbgi
