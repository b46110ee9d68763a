#pragma once
/// The Host check that guards a loopback daemon without a token against DNS rebinding: a page on
/// evil.example that rebinds its name to 127.0.0.1 still sends `Host: evil.example`, so only IP
/// literals of loopback, `localhost` and the names the operator configured are answered.
#include <string>
#include <vector>

namespace pbgi::server {

/// True for an IP literal of loopback: 127.0.0.0/8 as a dotted quad (inet_pton, so `127.1`,
/// `0x7f000001` and `127.evil.com` are not), `::1`, or `::ffff:127.x.y.z`.
bool is_loopback_address(const std::string& host);

/// Splits a Host header value into its host (lowercased, IPv6 without brackets) and port (digits,
/// or empty when absent). False when malformed: an unclosed bracket, an unbracketed IPv6, an
/// empty or non-numeric port, a bracketed name that is not IPv6.
bool split_host_header(const std::string& value, std::string& host, std::string& port);

/// What a request's Host may be: the listen address and port, and `--allow-host` names.
struct HostPolicy {
    std::string listen_host;         ///< from --listen
    int port = 0;                    ///< the bound port
    std::vector<std::string> names;  ///< --allow-host: a name, a name:port, or '*' for any
};

/// True when `value` (a Host header) names this server under `policy`: a configured name (with
/// our port or none; a configured name:port matches exactly), the listen address itself, any
/// host on a wildcard listen address (a token guards those), and on a loopback listen address
/// the loopback IP literals and `localhost`.
bool host_allowed(const HostPolicy& policy, const std::string& value);

}  // namespace pbgi::server
