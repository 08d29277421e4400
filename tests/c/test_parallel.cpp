// The persistent worker pool behind parallel_for: every task runs exactly once, the workers
// are reused across calls, exceptions reach the caller, calls may nest and run from several
// threads at once, and a fork() child gets a working pool of its own.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/parallel.hpp"
#include "sgmgrasp.h"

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
    for (int threads : {1, 2, 3, 16}) EXPECT_TRUE(each_task_once(threads)) << threads << " threads";
}

TEST(Parallel, OneThreadAsksForNoWorkerAndNoCallForMoreThanTheMaximum) {
    EXPECT_EQ(pool_helpers(100, 1), 0);
    EXPECT_EQ(pool_helpers(100, 0), 0);
    EXPECT_EQ(pool_helpers(1, 16), 0);
    EXPECT_EQ(pool_helpers(3, 16), 2);
    EXPECT_EQ(pool_helpers(100, 4), 3);
    EXPECT_EQ(pool_helpers(100000, 300), SGG_MAX_THREADS - 1);
}

TEST(Parallel, ThreeHundredThreadsAreCappedAtSggMaxThreads) {
    // Every task waits until SGG_MAX_THREADS distinct threads have entered one (or 60 s
    // pass), so the workers must all join whatever the scheduler does; then exactly that
    // many threads ran the call, each task once, and the pool holds one worker fewer.
    constexpr int kTasks = 2000;
    std::vector<std::atomic<int>> runs(kTasks);
    std::set<std::thread::id> seen;
    std::mutex lock;
    std::condition_variable all_in;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
    parallel_for(kTasks, 300, [&](int t) {
        runs[size_t(t)].fetch_add(1);
        std::unique_lock<std::mutex> g(lock);
        seen.insert(std::this_thread::get_id());
        if (seen.size() >= size_t(SGG_MAX_THREADS)) all_in.notify_all();
        all_in.wait_until(g, deadline, [&] { return seen.size() >= size_t(SGG_MAX_THREADS); });
    });
    EXPECT_LT(std::chrono::steady_clock::now(), deadline) << "the workers did not all join";
    EXPECT_EQ(seen.size(), size_t(SGG_MAX_THREADS));
    EXPECT_EQ(pool_worker_count(), SGG_MAX_THREADS - 1);
    for (int t = 0; t < kTasks; ++t) ASSERT_EQ(runs[size_t(t)].load(), 1) << "task " << t;
}

TEST(Parallel, AOneThreadCallIsNeverJoinedByAWorkerWokenForAnother) {
    // A call on one thread has nothing to share: no worker may take part in it, not even one
    // woken by another thread's call meanwhile (it would run the call's tasks, and wait on
    // it, spinning, until the caller finished).
    parallel_for(64, 4, [](int) {});  // the workers exist
    std::atomic<bool> done{false};
    std::thread other([&] {
        while (!done.load()) parallel_for(16, 4, [](int) { std::this_thread::sleep_for(std::chrono::microseconds(50)); });
    });
    const std::thread::id caller = std::this_thread::get_id();
    std::atomic<int> elsewhere{0};
    std::function<void(int)> task = [&](int) {
        if (std::this_thread::get_id() != caller) elsewhere.fetch_add(1);
        std::this_thread::sleep_for(std::chrono::microseconds(200));
    };
    parallel_for_tasks(400, 1, task);  // not the inline path of parallel_for: the pool's
    done = true;
    other.join();
    EXPECT_EQ(elsewhere.load(), 0) << "tasks of a one-thread call ran on a pool worker";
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

TEST(Parallel, APairRunsMainOnTheCallerAndEachPartOnce) {
    for (int threads : {1, 2, 4}) {
        const std::thread::id caller = std::this_thread::get_id();
        std::vector<std::string> order;
        std::mutex lock;
        std::thread::id main_thread;
        parallel_pair(
            [&] {
                main_thread = std::this_thread::get_id();
                std::lock_guard<std::mutex> hold(lock);
                order.push_back("main");
            },
            [&] {
                std::lock_guard<std::mutex> hold(lock);
                order.push_back("side");
            },
            threads);
        EXPECT_EQ(main_thread, caller) << threads;
        ASSERT_EQ(order.size(), 2u) << threads;
        EXPECT_NE(order[0], order[1]) << threads;
        if (threads == 1) {
            EXPECT_EQ(order, (std::vector<std::string>{"main", "side"}));
        }
    }
    EXPECT_THROW(parallel_pair([] {}, [] { throw std::runtime_error("side"); }, 2), std::runtime_error);
}

TEST(Parallel, APairsWorkerJoinsMainsLoopOnceItsSideIsDone) {
    // Task 0 of main's loop waits for task 1 to start: one thread alone would wait forever
    // (here: 20 s), so both start only where the worker that ran side, free again, joins.
    std::mutex lock;
    std::condition_variable started;
    bool second_started = false, joined = false;
    std::thread::id task_thread[2];
    parallel_pair(
        [&] {
            parallel_for(2, 2, [&](int task) {
                std::unique_lock<std::mutex> hold(lock);
                task_thread[task] = std::this_thread::get_id();
                if (task == 1) {
                    second_started = true;
                    started.notify_all();
                    return;
                }
                joined = started.wait_for(hold, std::chrono::seconds(20), [&] { return second_started; });
            });
        },
        [] { std::this_thread::sleep_for(std::chrono::milliseconds(20)); }, 2);
    EXPECT_TRUE(joined) << "no worker joined main's parallel_for after side";
    EXPECT_NE(task_thread[0], task_thread[1]);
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
