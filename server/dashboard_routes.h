#pragma once
/// The browser dashboard (issue 15) and the routes it needs beyond the job API: the static
/// files at `/` and `/dashboard/`, `GET /v1/events` (every job's changes as one event stream),
/// `GET /v1/settings` (the settings table, so forms build themselves), a job's AOV list and
/// previews, and `GET /v1/compare` (two jobs' images compared). Its rows of the route table
/// are added by add_dashboard_routes (routes.h).
#include <string>

#include "config.h"
#include "database.h"
#include "scheduler.h"

namespace httplib {
struct Request;
struct Response;
}  // namespace httplib

namespace pbgi::server {

/// True for the dashboard's static paths, which carry no data and are served without a token
/// (the page asks for the token, then sends it with every API request).
bool is_dashboard_asset_path(const std::string& path);

/// A bodiless GET of a dashboard path: HttpApi's precheck lets it through without the token
/// (after its path, header and Host checks; the body checks have nothing to check).
bool is_token_free_dashboard_request(const httplib::Request& req);

/// Answers `GET /v1/jobs/{id}/output.png?aov=...&exposure=...` (a preview rendered from the
/// job's EXR) and returns true when the request has either parameter; false leaves the request
/// to the plain output route. Throws ApiError for a bad preview request.
bool serve_output_preview(const httplib::Request& req, httplib::Response& res, const Config& config,
                          Scheduler& scheduler);

}  // namespace pbgi::server
