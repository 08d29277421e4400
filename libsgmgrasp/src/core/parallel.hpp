// Deterministic fork-join parallelism on a persistent pool of worker threads: the work is
// cut into a fixed number of tasks that does not depend on the thread count, so results are
// identical for any number of threads (each task writes only its own output range).
#pragma once

#include <functional>

namespace sgg::detail {

// Runs fn(task) for task in [0, num_tasks) on the calling thread and up to `threads` - 1
// of the process's pool workers (1 = inline, no worker involved). The workers are started
// on first use, grow to the largest count asked for, and wait between calls instead of
// being started per call. Several threads may call this at once, and a task may call it
// again (the caller always works on its own call, so nothing waits on a busy worker). The
// first exception thrown by a task is rethrown here once the running tasks have ended;
// the tasks not yet started are skipped. In a child of fork() the pool starts empty again:
// the parent's workers do not exist there.
void parallel_for_tasks(int num_tasks, int threads, const std::function<void(int)>& fn);

template <typename Fn>
void parallel_for(int num_tasks, int threads, Fn&& fn) {
    if (num_tasks <= 0) return;
    if (threads <= 1 || num_tasks == 1) {
        for (int t = 0; t < num_tasks; ++t) fn(t);
        return;
    }
    parallel_for_tasks(num_tasks, threads, std::function<void(int)>(std::ref(fn)));
}

// Runs main() on the calling thread and side() beside it on a pool worker (threads >= 2; 1:
// main, then side, inline). Once side is done its worker is free again, so a parallel_for
// inside main gets it for the rest of main's work. Both have run when this returns, unless
// one threw: the first exception is rethrown (and the other part may not have run).
void parallel_pair(const std::function<void()>& main, const std::function<void()>& side, int threads);

// The pool's current number of worker threads (for tests).
int pool_worker_count();
// How many pool workers a call of parallel_for_tasks asks for: threads - 1, at most
// num_tasks - 1 and SGG_MAX_THREADS - 1, 0 (run inline, nothing queued) for one thread.
int pool_helpers(int num_tasks, int threads);

}  // namespace sgg::detail
