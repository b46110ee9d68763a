#pragma once
/// The transport's figures on /metrics: what an operator watches to see slow clients, connection
/// floods and stream floods (issue 18) happen: connections open, accepted, refused by cap, cut by
/// a deadline, reused; handler threads; event streams open and refused.
#include <string>

#include "asio_server.h"
#include "stream_limit.h"

namespace pbgi::server {

/// Prometheus text: pbgid_http_connections_* and pbgid_http_handler_* from `transport` (null
/// under --http-transport=httplib, which keeps no such counts), pbgid_http_event_streams_*
/// from the stream caps (either transport).
std::string connection_metrics_text(const AsioServer::Counters* transport, int streams_open,
                                    const StreamLimit::Totals& streams);

}  // namespace pbgi::server
