// pbgid_build_info: what was built, as labels (the Prometheus convention for versions).
#include <sstream>

#include "git_commit.h"  // generated at every build (server/git_commit.cmake)
#include "metrics.h"

#ifndef PBGI_BUILD_TYPE
#define PBGI_BUILD_TYPE "unknown"
#endif

namespace pbgi::server {

namespace {

std::string compiler() {
#if defined(__clang__)
    return "clang " __clang_version__;
#elif defined(__GNUC__)
    return "gcc " __VERSION__;
#else
    return "unknown";
#endif
}

}  // namespace

std::string build_info_text() {
    std::ostringstream o;
    o << "# HELP pbgid_build_info The build of this pbgid: version, git commit, compiler, build "
         "type.\n# TYPE pbgid_build_info gauge\n"
      << "pbgid_build_info{version=\"" << prometheus_label(PBGI_VERSION) << "\",commit=\""
      << prometheus_label(PBGI_GIT_COMMIT) << "\",compiler=\"" << prometheus_label(compiler())
      << "\",build_type=\"" << prometheus_label(PBGI_BUILD_TYPE) << "\"} 1\n";
    return o.str();
}

}  // namespace pbgi::server
