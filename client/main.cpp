// pbgi: the command line. Each subcommand lives in its own file; this one parses and maps
// errors to exit codes (0 ok, 1 a failed job or comparison, 2 bad input, 3 internal error).
#include <CLI/CLI.hpp>
#include <cstdio>

#include "compare.h"
#include "render_command.h"
#include "settings_command.h"
#include "submit.h"
#include "util/error.h"

int main(int argc, char** argv) {
    CLI::App app{"pbgi: point-based global illumination renderer"};
    app.set_version_flag("--version", PBGI_VERSION);
    app.require_subcommand(1);
    pbgi::RenderCommandArgs ra;
    CLI::App* render = pbgi::add_render_command(app, ra);
    pbgi::CompareArgs ca;
    CLI::App* compare = pbgi::add_compare_command(app, ca);
    pbgi::SettingsArgs sta;
    CLI::App* settings = pbgi::add_settings_command(app, sta);
    pbgi::ServerArgs sa;
    pbgi::add_server_commands(app, sa);
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        // --help and --version exit 0; every usage error is bad input, 2 as documented (CLI11's
        // own codes, 105 to 109, would say which parse step failed, which no caller checks).
        return app.exit(e) == 0 ? 0 : 2;
    }
    try {
        if (*render) return pbgi::run_render(ra);
        if (*compare) return pbgi::run_compare(ca);
        if (*settings) return pbgi::run_settings_command(sta);
        if (sa.selected()) return pbgi::run_server_command(sa);
    } catch (const pbgi::Error& e) {
        std::fprintf(stderr, "pbgi: %s\n", e.what());
        return 2;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "pbgi: internal error: %s\n", e.what());
        return 3;
    }
    return 0;
}
