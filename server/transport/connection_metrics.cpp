#include "connection_metrics.h"

#include <cstdint>
#include <sstream>

namespace pbgi::server {
namespace {

void family(std::ostringstream& o, const char* name, const char* type, const char* help) {
    o << "# HELP " << name << " " << help << "\n# TYPE " << name << " " << type << "\n";
}

void sample(std::ostringstream& o, const char* name, const char* labels, uint64_t v) {
    o << name << labels << " " << v << "\n";
}

}  // namespace

std::string connection_metrics_text(const AsioServer::Counters* t, int streams_open,
                                    const StreamLimit::Totals& s) {
    std::ostringstream o;
    if (t) {
        const char* n = "pbgid_http_connections_open";
        family(o, n, "gauge", "Connections open now.");
        sample(o, n, "", uint64_t(t->open));
        n = "pbgid_http_connections_open_peak";
        family(o, n, "gauge", "Most connections open at once since the start.");
        sample(o, n, "", uint64_t(t->peak_open));
        n = "pbgid_http_connections_accepted_total";
        family(o, n, "counter", "Connections accepted (not refused at a cap).");
        sample(o, n, "", t->accepted);
        n = "pbgid_http_connections_refused_total";
        family(o, n, "counter",
               "Connections refused at a cap and closed: per_client_cap (429, "
               "--max-connections-per-client), max_connections (503, --max-connections).");
        sample(o, n, "{reason=\"per_client_cap\"}", t->refused_per_client);
        sample(o, n, "{reason=\"max_connections\"}", t->refused_total);
        n = "pbgid_http_connections_timed_out_total";
        family(o, n, "counter",
               "Connections answered 408 and closed: a request head slower than --head-timeout "
               "(phase=head) or a body slower than its deadline (phase=body).");
        sample(o, n, "{phase=\"head\"}", t->head_timeouts);
        sample(o, n, "{phase=\"body\"}", t->body_timeouts);
        n = "pbgid_http_connections_idle_closed_total";
        family(o, n, "counter",
               "Connections closed before a byte of a request: idle past --keep-alive, or new "
               "and silent for --head-timeout.");
        sample(o, n, "", t->idle_closed);
        n = "pbgid_http_connections_requests_total";
        family(o, n, "counter", "Request heads read.");
        sample(o, n, "", t->requests);
        n = "pbgid_http_connections_keep_alive_requests_total";
        family(o, n, "counter", "Requests read on a connection that had served one before.");
        sample(o, n, "", t->keep_alive_requests);
        n = "pbgid_http_handler_threads";
        family(o, n, "gauge", "Threads running request handlers now.");
        sample(o, n, "", t->handler_threads);
        n = "pbgid_http_handler_threads_peak";
        family(o, n, "gauge", "Most handler threads at once since the start.");
        sample(o, n, "", t->handler_threads_peak);
        n = "pbgid_http_handler_queue";
        family(o, n, "gauge", "Complete requests waiting for a handler thread.");
        sample(o, n, "", t->handler_queue);
    }
    const char* n = "pbgid_http_event_streams_open";
    family(o, n, "gauge", "Event streams (/v1/jobs/{id}/events, /v1/events) open now.");
    sample(o, n, "", uint64_t(streams_open));
    n = "pbgid_http_event_streams_admitted_total";
    family(o, n, "counter", "Event streams admitted under the stream caps.");
    sample(o, n, "", s.admitted);
    n = "pbgid_http_event_streams_refused_total";
    family(o, n, "counter",
           "Event streams refused 429 too_many_streams: per_client_cap "
           "(--max-streams-per-client), max_event_streams (--max-event-streams).");
    sample(o, n, "{reason=\"per_client_cap\"}", s.refused_per_client);
    sample(o, n, "{reason=\"max_event_streams\"}", s.refused_total);
    return o.str();
}

}  // namespace pbgi::server
