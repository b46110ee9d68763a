#include "host_check.h"

#include <arpa/inet.h>

#include <algorithm>
#include <cctype>
#include <cstring>

namespace pbgi::server {
namespace {

std::string lower(std::string s) {
    for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

bool all_digits(const std::string& s) {
    return !s.empty() &&
           std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

}  // namespace

bool is_loopback_address(const std::string& host) {
    in_addr v4{};
    if (inet_pton(AF_INET, host.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
    in6_addr v6{};
    if (inet_pton(AF_INET6, host.c_str(), &v6) != 1) return false;
    static const unsigned char loopback[16] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1};
    if (std::memcmp(v6.s6_addr, loopback, 16) == 0) return true;
    // ::ffff:127.x.y.z, the IPv4-mapped form of 127.0.0.0/8.
    static const unsigned char mapped[12] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0xff, 0xff};
    return std::memcmp(v6.s6_addr, mapped, 12) == 0 && v6.s6_addr[12] == 127;
}

bool split_host_header(const std::string& value, std::string& host, std::string& port) {
    host.clear();
    port.clear();
    std::string v = lower(value);
    if (v.empty()) return false;
    std::string rest;
    if (v[0] == '[') {
        const size_t close = v.find(']');
        if (close == std::string::npos) return false;
        host = v.substr(1, close - 1);
        in6_addr a{};
        if (inet_pton(AF_INET6, host.c_str(), &a) != 1) return false;
        rest = v.substr(close + 1);
    } else {
        const size_t colon = v.find(':');
        if (colon != std::string::npos && v.find(':', colon + 1) != std::string::npos)
            return false;  // IPv6 must be bracketed (RFC 3986 3.2.2)
        host = v.substr(0, colon);
        rest = colon == std::string::npos ? "" : v.substr(colon);
    }
    if (host.empty()) return false;
    if (!rest.empty()) {
        if (rest[0] != ':' || !all_digits(rest.substr(1)) || rest.size() > 6) return false;
        port = rest.substr(1);
    }
    return true;
}

bool host_allowed(const HostPolicy& policy, const std::string& value) {
    std::string host, port;
    if (!split_host_header(value, host, port)) return false;
    const bool our_port = port.empty() || std::stoi(port) == policy.port;
    for (const std::string& name : policy.names) {
        if (name == "*") return true;
        // A configured name:port (a proxy on another port) matches the whole value.
        if (lower(name) == lower(value)) return true;
        if (our_port && lower(name) == host) return true;
    }
    if (!our_port) return false;
    const std::string listen = lower(policy.listen_host);
    // A wildcard bind answers on every address; the token guards it.
    if (listen == "0.0.0.0" || listen == "::") return true;
    if (host == listen) return true;
    const bool loopback_listen = listen == "localhost" || is_loopback_address(listen);
    return loopback_listen && (host == "localhost" || is_loopback_address(host));
}

}  // namespace pbgi::server
