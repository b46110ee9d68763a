#pragma once
/// `pbgi submit`, `pbgi jobs` and `pbgi cancel`: the client side of pbgid. Plain HTTP/1.1 over a
/// socket (pbgid serves loopback, or a token behind a TLS proxy), so the client needs no HTTP
/// library.
#include <CLI/CLI.hpp>
#include <string>
#include <vector>

#include "render_options.h"

namespace pbgi {

/// Options of the three server subcommands.
struct ServerArgs {
    std::string server;      ///< http://host:port (default $PBGI_SERVER or 127.0.0.1:8642)
    std::string token_file;  ///< bearer token file (default $PBGI_TOKEN_FILE)
    // submit: the options `render` takes too, and the job's priority
    RenderOptions render;
    int priority = 50;
    // jobs
    std::string state;
    int limit = 20;
    // cancel
    std::string job;

    CLI::App* submit = nullptr;
    CLI::App* jobs = nullptr;
    CLI::App* cancel = nullptr;
    bool selected() const { return (submit && *submit) || (jobs && *jobs) || (cancel && *cancel); }
};

/// Adds the `submit`, `jobs` and `cancel` subcommands to `app`.
void add_server_commands(CLI::App& app, ServerArgs& args);

/// Runs whichever of them was chosen. Returns the exit code (0 ok, 1 the job failed or was
/// canceled); throws pbgi::Error for usage and connection problems.
int run_server_command(const ServerArgs& args);

}  // namespace pbgi
