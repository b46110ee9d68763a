#pragma once
/// The dashboard's static files (server/dashboard/), compiled into pbgid by embed.cmake.
#include <cstddef>
#include <vector>

namespace pbgi::server {

/// One embedded file: its path under server/dashboard/ and its bytes.
struct DashboardAsset {
    const char* path;
    const unsigned char* data;
    size_t size;
};

/// Every embedded file (generated: build/server/dashboard_assets.cpp).
const std::vector<DashboardAsset>& dashboard_assets();

}  // namespace pbgi::server
