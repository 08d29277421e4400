#include "core/process_local.hpp"

#include <pthread.h>

namespace sgg::detail {

namespace {

std::atomic<uint64_t> g_fork_generation{0};

void count_fork_in_child() { g_fork_generation.fetch_add(1, std::memory_order_relaxed); }

}  // namespace

uint64_t fork_generation() {
    // Registered before the first ProcessLocal entry exists (every get() calls this first),
    // so no fork after it goes uncounted.
    static const bool registered = pthread_atfork(nullptr, nullptr, &count_fork_in_child) == 0;
    (void)registered;
    return g_fork_generation.load(std::memory_order_relaxed);
}

namespace {
// Registers the handler while the library is loaded, so that the first registration never
// runs on a thread that a fork() might leave half-way through it.
const uint64_t g_generation_at_load = fork_generation();
}  // namespace

}  // namespace sgg::detail
