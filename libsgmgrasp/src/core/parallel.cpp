#include "core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "core/process_local.hpp"
#include "sgmgrasp.h"

namespace sgg::detail {

namespace {

// One parallel_for call: its tasks are claimed one at a time by the caller and the workers
// that joined it.
struct Job {
    const std::function<void(int)>* fn = nullptr;
    int num_tasks = 0;
    std::atomic<int> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr failure;  // written once, by the task that set `failed`
    int helpers_wanted = 0;      // workers that may still join, > 0 while queued (pool mutex)
    int active = 0;              // workers working on it now (pool mutex)
};

// Claims and runs tasks until none is left; after a failure the rest are claimed unrun.
void work_on(Job& job) {
    for (;;) {
        const int t = job.next.fetch_add(1);
        if (t >= job.num_tasks) return;
        if (job.failed.load()) continue;
        try {
            (*job.fn)(t);
        } catch (...) {
            if (!job.failed.exchange(true)) job.failure = std::current_exception();
        }
    }
}

class Pool {
public:
    // Runs the job's tasks on the caller and up to `helpers` workers. With `caller_first`, the
    // caller runs that first, while the workers start on the job's tasks; an exception it
    // throws is the job's failure once the job's tasks have ended.
    void run(Job& job, int helpers, const std::function<void()>* caller_first = nullptr) {
        if (helpers <= 0) {  // nothing to share: never queued, so no worker can take it
            run_caller_first(job, caller_first);
            work_on(job);
            return;
        }
        {
            std::lock_guard<std::mutex> lock(mutex_);
            while (int(workers_.size()) < helpers) workers_.emplace_back([this] { work(); });
            job.helpers_wanted = helpers;
            queue_.push_back(&job);
        }
        for (int i = 0; i < helpers; ++i) work_ready_.notify_one();
        run_caller_first(job, caller_first);
        work_on(job);
        std::unique_lock<std::mutex> lock(mutex_);
        // Every task is claimed: no worker may join any more; wait for those inside.
        for (auto it = queue_.begin(); it != queue_.end(); ++it)
            if (*it == &job) {
                queue_.erase(it);
                break;
            }
        job_done_.wait(lock, [&] { return job.active == 0; });
    }

    int worker_count() {
        std::lock_guard<std::mutex> lock(mutex_);
        return int(workers_.size());
    }

private:
    static void run_caller_first(Job& job, const std::function<void()>* caller_first) {
        if (!caller_first) return;
        try {
            (*caller_first)();
        } catch (...) {
            if (!job.failed.exchange(true)) job.failure = std::current_exception();
        }
    }

    void work() {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            work_ready_.wait(lock, [&] { return !queue_.empty(); });
            // A queued job always wants a helper: it leaves the queue with its last one.
            Job* job = queue_.front();
            if (--job->helpers_wanted == 0) queue_.pop_front();
            ++job->active;
            lock.unlock();
            work_on(*job);
            lock.lock();
            if (--job->active == 0) job_done_.notify_all();
        }
    }

    std::mutex mutex_;
    std::condition_variable work_ready_, job_done_;
    std::deque<Job*> queue_;  // jobs that still take helpers (helpers_wanted > 0), oldest first
    std::vector<std::thread> workers_;
};

// One pool per process, never destroyed: its workers wait for work until the process ends
// (joining them from a static destructor would race with exit() called from any thread). A
// fork() child starts a pool of its own on first use and never touches the parent's, whose
// workers and lock state do not exist there (core/process_local.hpp).
ProcessLocal<Pool> g_pool;

}  // namespace

int pool_helpers(int num_tasks, int threads) { return std::max(0, std::min({threads, num_tasks, SGG_MAX_THREADS}) - 1); }

void parallel_for_tasks(int num_tasks, int threads, const std::function<void(int)>& fn) {
    Job job;
    job.fn = &fn;
    job.num_tasks = num_tasks;
    g_pool.get().run(job, pool_helpers(num_tasks, threads));
    if (job.failure) std::rethrow_exception(job.failure);
}

void parallel_pair(const std::function<void()>& main, const std::function<void()>& side, int threads) {
    // side is a job of one task that a worker takes while the caller runs main; the caller
    // runs it itself if no worker has taken it by then.
    const std::function<void(int)> side_task = [&](int) { side(); };
    Job job;
    job.fn = &side_task;
    job.num_tasks = 1;
    g_pool.get().run(job, threads > 1 ? 1 : 0, &main);
    if (job.failure) std::rethrow_exception(job.failure);
}

int pool_worker_count() { return g_pool.get().worker_count(); }

}  // namespace sgg::detail
