#include <thread>

#include "http_handlers.h"

namespace pbgi::server {

EventPull*& current_event_pull() {
    thread_local EventPull* pull = nullptr;
    return pull;
}

void event_stream_wait(std::chrono::milliseconds ms) {
    if (EventPull* p = current_event_pull())
        p->wait = ms;
    else
        std::this_thread::sleep_for(ms);
}

}  // namespace pbgi::server
