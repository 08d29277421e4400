// Deterministic fork-join parallelism: the work is cut into a fixed number of
// tasks that does not depend on the thread count, so results are identical for
// any number of threads (each task writes only its own output range).
#pragma once

#include <algorithm>
#include <atomic>
#include <exception>
#include <thread>
#include <vector>

namespace sgg::detail {

// Runs fn(task) for task in [0, num_tasks) on up to `threads` threads (1 = inline,
// no thread is started). The first exception thrown by a task is rethrown here.
template <typename Fn>
void parallel_for(int num_tasks, int threads, Fn&& fn) {
    if (num_tasks <= 0) return;
    threads = std::max(1, std::min(threads, num_tasks));
    if (threads == 1) {
        for (int t = 0; t < num_tasks; ++t) fn(t);
        return;
    }
    std::atomic<int> next{0};
    std::exception_ptr failure;
    std::atomic<bool> failed{false};
    auto worker = [&]() {
        for (;;) {
            const int t = next.fetch_add(1);
            if (t >= num_tasks || failed.load()) return;
            try {
                fn(t);
            } catch (...) {
                if (!failed.exchange(true)) failure = std::current_exception();
                return;
            }
        }
    };
    std::vector<std::thread> pool;
    pool.reserve(threads - 1);
    for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
    if (failure) std::rethrow_exception(failure);
}

}  // namespace sgg::detail
