#pragma once
/// api/openapi.yaml compiled into pbgid (server/CMakeLists.txt, dashboard/embed.cmake), served at
/// GET /v1/openapi.yaml so the daemon documents the API it speaks.
#include "dashboard_assets.h"

namespace pbgi::server {

/// One entry: openapi.yaml (generated: build/server/openapi_asset.cpp).
const std::vector<DashboardAsset>& openapi_assets();

}  // namespace pbgi::server
