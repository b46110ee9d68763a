// `pbgi settings`: the settings table, and the generator of its committed documentation.
#include "settings_command.h"

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "render/settings_table.h"
#include "settings_docs.h"
#include "util/error.h"

namespace pbgi {
namespace {

// Rewrites the generated block of one docs file.
void update_file(const std::string& path, const char* begin, const char* end,
                 const std::string& block) {
    std::ifstream in(path);
    if (!in) throw OutputError(path, "cannot read");
    std::ostringstream text;
    text << in.rdbuf();
    std::string updated;
    try {
        updated = replace_generated(text.str(), begin, end, block);
    } catch (const std::runtime_error& e) {
        throw OutputError(path, e.what());
    }
    if (updated == text.str()) return;
    std::ofstream out(path);
    out << updated;
    if (!out) throw OutputError(path, "cannot write");
    std::fprintf(stderr, "updated %s\n", path.c_str());
}

}  // namespace

CLI::App* add_settings_command(CLI::App& app, SettingsArgs& args) {
    CLI::App* cmd = app.add_subcommand("settings", "list the render settings (key, default, doc)");
    auto* md = cmd->add_flag("--markdown", args.markdown, "as docs/settings.md's settings table");
    auto* oa = cmd->add_flag("--openapi", args.openapi, "as api/openapi.yaml's Settings schema");
    auto* js = cmd->add_flag("--json", args.json, "as JSON rows");
    auto* up = cmd->add_option("--update-docs", args.update_docs,
                               "rewrite the generated blocks of DIR/docs/settings.md (settings "
                               "and presets tables) and DIR/api/openapi.yaml");
    md->excludes(oa)->excludes(js)->excludes(up);
    oa->excludes(js)->excludes(up);
    js->excludes(up);
    return cmd;
}

int run_settings_command(const SettingsArgs& args) {
    if (!args.update_docs.empty()) {
        update_file(args.update_docs + "/docs/settings.md", kMarkdownBegin, kMarkdownEnd,
                    settings_markdown());
        update_file(args.update_docs + "/docs/settings.md", kPresetsBegin, kPresetsEnd,
                    presets_markdown());
        update_file(args.update_docs + "/api/openapi.yaml", kOpenapiBegin, kOpenapiEnd,
                    settings_openapi_yaml());
    } else if (args.markdown) {
        std::fputs(settings_markdown().c_str(), stdout);
    } else if (args.openapi) {
        std::fputs(settings_openapi_yaml().c_str(), stdout);
    } else if (args.json) {
        std::printf("%s\n", settings_rows_json().dump(2).c_str());
    } else {
        std::printf("%-22s %-9s %-10s %s\n", "preset", "none", "-",
                    "draft, preview or final; applied first, explicit keys override it");
        for (const SettingSpec& r : settings_table())
            std::printf("%-22s %-9s %-10s %s\n", r.key.c_str(),
                        setting_text(r.default_value()).c_str(), stage_name(r.stage),
                        r.doc.c_str());
    }
    return 0;
}

}  // namespace pbgi
