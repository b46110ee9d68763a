#pragma once
/// The client side of pbgid: `submit` (upload if new, submit, follow, download), `wait`,
/// `get`, `jobs` and `cancel`, over HTTP(S) through cpp-httplib (client/http_client.h).
#include <CLI/CLI.hpp>
#include <string>

#include "http_client.h"
#include "render_options.h"

namespace pbgi {

/// Options of the server subcommands.
struct ServerArgs {
    Connection connection;
    // submit: the options `render` takes too, and the job's priority
    RenderOptions render;
    int priority = 50;
    // wait, get, cancel
    std::string job, output;
    std::string progress = "auto";
    bool quiet = false;
    // jobs
    std::string state;
    int limit = 0;         ///< most jobs listed; 0 = all
    int page_size = 1000;  ///< jobs per GET /v1/jobs

    CLI::App* submit = nullptr;
    CLI::App* wait = nullptr;
    CLI::App* get = nullptr;
    CLI::App* jobs = nullptr;
    CLI::App* cancel = nullptr;
    /// Whether one of these subcommands was chosen.
    bool selected() const;
};

/// Adds the `submit`, `wait`, `get`, `jobs` and `cancel` subcommands to `app`.
void add_server_commands(CLI::App& app, ServerArgs& args);

/// Runs whichever of them was chosen. Returns the exit code (0 ok, 1 the job failed or was
/// canceled); throws pbgi::Error for usage and connection problems.
int run_server_command(const ServerArgs& args);

/// `pbgi submit`.
int run_submit(const ServerArgs& args);
/// `pbgi wait`, `pbgi get`, `pbgi jobs` and `pbgi cancel` (client/job_commands.cpp).
int run_wait(const ServerArgs& args);
int run_get(const ServerArgs& args);
int run_jobs(const ServerArgs& args);
int run_cancel(const ServerArgs& args);

}  // namespace pbgi
