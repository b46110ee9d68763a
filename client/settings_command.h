#pragma once
/// `pbgi settings [--markdown | --openapi | --json | --update-docs DIR]`: the settings table, as a
/// plain list, as docs/settings.md's table, as api/openapi.yaml's Settings schema, or as JSON rows;
/// or written into DIR/docs/settings.md and DIR/api/openapi.yaml between their markers. The
/// committed docs are this command's output (a unit test compares them).
#include <string>

namespace CLI {
class App;
}

namespace pbgi {

/// What `pbgi settings` was asked.
struct SettingsArgs {
    bool markdown = false;  ///< the docs/settings.md table
    bool openapi = false;   ///< the OpenAPI Settings schema (YAML)
    bool json = false;      ///< every row as JSON
    std::string
        update_docs;  ///< a source folder whose docs/settings.md and api/openapi.yaml to rewrite
};

/// Registers the `settings` subcommand on `app`, parsing into `args`; returns it.
CLI::App* add_settings_command(CLI::App& app, SettingsArgs& args);

/// Prints the table in the asked form to stdout, or rewrites the docs; returns 0. Throws
/// OutputError for a docs file it cannot read or write.
int run_settings_command(const SettingsArgs& args);

}  // namespace pbgi
