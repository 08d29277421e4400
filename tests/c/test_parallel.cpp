// The persistent worker pool behind parallel_for: every task runs exactly once, the workers
// are reused across calls, exceptions reach the caller, calls may nest and run from several
// threads at once, and a fork() child gets a working pool of its own.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include "core/parallel.hpp"

using namespace sgg::detail;

namespace {

// How many distinct threads ran 64 tasks of 200 us each on `threads` threads.
size_t threads_used(int threads) {
    std::set<std::thread::id> seen;
    std::mutex lock;
    parallel_for(64, threads, [&](int) {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
        std::lock_guard<std::mutex> g(lock);
        seen.insert(std::this_thread::get_id());
    });
    return seen.size();
}

// Runs 1000 tasks on `threads` threads; true if each ran exactly once.
bool each_task_once(int threads) {
    std::vector<std::atomic<int>> runs(1000);
    parallel_for(int(runs.size()), threads, [&](int t) { runs[size_t(t)].fetch_add(1); });
    for (const auto& r : runs)
        if (r.load() != 1) return false;
    return true;
}

}  // namespace

TEST(Parallel, EveryTaskRunsOnceAtAnyThreadCount) {
    for (int threads : {1, 2, 3, 16, 300}) EXPECT_TRUE(each_task_once(threads)) << threads << " threads";
}

TEST(Parallel, WorkersPersistAcrossCalls) {
    parallel_for(64, 4, [](int) {});
    const int workers = pool_worker_count();
    EXPECT_GE(workers, 3);
    size_t most = 0;
    for (int call = 0; call < 20; ++call) most = std::max(most, threads_used(4));
    EXPECT_EQ(pool_worker_count(), workers) << "no worker is started for a call the pool can already serve";
    EXPECT_GE(most, 2u) << "the workers took part";
    EXPECT_LE(most, 4u) << "at most `threads` threads work on one call";
}

TEST(Parallel, TheFirstExceptionReachesTheCallerAndThePoolStaysUsable) {
    try {
        parallel_for(100, 4, [&](int t) {
            if (t == 7) throw std::runtime_error("task 7");
        });
        ADD_FAILURE() << "no exception";
    } catch (const std::runtime_error& e) {
        EXPECT_STREQ(e.what(), "task 7");
    }
    EXPECT_TRUE(each_task_once(4));
}

TEST(Parallel, NestedAndConcurrentCallsFinish) {
    std::atomic<long> sum{0};
    std::vector<std::thread> callers;
    for (int c = 0; c < 4; ++c)
        callers.emplace_back([&] {
            parallel_for(8, 3, [&](int outer) {
                parallel_for(16, 3, [&](int inner) { sum.fetch_add(outer * 16 + inner); });
            });
        });
    for (auto& t : callers) t.join();
    EXPECT_EQ(sum.load(), 4L * (127L * 128L / 2));
}

TEST(Parallel, AForkChildGetsAWorkingPool) {
    parallel_for(64, 4, [](int) {});  // the parent's workers exist and wait
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
        // The parent's workers are not here: a pool that kept them would leave all the
        // work to this thread (or wait forever on a lock one of them held).
        const bool ok = each_task_once(4) && threads_used(4) >= 2;
        _exit(ok ? 0 : 1);
    }
    int status = 0;
    for (int waited_ms = 0; waited_ms < 20000; waited_ms += 10) {
        if (waitpid(child, &status, WNOHANG) == child) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        if (waited_ms + 10 >= 20000) {
            kill(child, SIGKILL);
            waitpid(child, &status, 0);
            FAIL() << "the child's parallel_for hung";
        }
    }
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 0);
    EXPECT_TRUE(each_task_once(4)) << "the parent's pool still works";
}
