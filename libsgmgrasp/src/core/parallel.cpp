#include "core/parallel.hpp"

#include <pthread.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <new>
#include <thread>
#include <vector>

namespace sgg::detail {

namespace {

constexpr int kMaxPoolThreads = 256;  // SGG_MAX_THREADS: the pool never holds more workers

// One parallel_for call: its tasks are claimed one at a time by the caller and the workers
// that joined it.
struct Job {
    const std::function<void(int)>* fn = nullptr;
    int num_tasks = 0;
    std::atomic<int> next{0};
    std::atomic<bool> failed{false};
    std::exception_ptr failure;  // written once, by the task that set `failed`
    int helpers_wanted = 0;      // workers that may still join (pool mutex)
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
    void run(Job& job, int helpers) {
        {
            std::lock_guard<std::mutex> lock(mutex_);
            while (int(workers_.size()) < helpers) workers_.emplace_back([this] { work(); });
            job.helpers_wanted = helpers;
            queue_.push_back(&job);
        }
        for (int i = 0; i < helpers; ++i) work_ready_.notify_one();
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
    void work() {
        std::unique_lock<std::mutex> lock(mutex_);
        for (;;) {
            work_ready_.wait(lock, [&] { return !queue_.empty(); });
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
    std::deque<Job*> queue_;  // jobs that still take helpers, oldest first
    std::vector<std::thread> workers_;
};

// The pool is never destroyed: its workers wait for work until the process ends (joining
// them from a static destructor would race with exit() called from any thread).
std::mutex g_pool_lock;
Pool* g_pool = nullptr;
// A fork() child has only the thread that forked: the parent's pool, its workers and its
// lock state are not usable there, so the child starts a new pool on first use. The old
// one stays reachable here rather than leaking.
std::vector<Pool*>* g_abandoned_pools = nullptr;

void forget_pool_in_child() {
    if (g_pool) {
        if (!g_abandoned_pools) g_abandoned_pools = new std::vector<Pool*>();
        g_abandoned_pools->push_back(g_pool);
    }
    g_pool = nullptr;
    new (&g_pool_lock) std::mutex();  // it may have been held by a thread that is gone
}

Pool& pool() {
    static const bool registered = [] { return pthread_atfork(nullptr, nullptr, &forget_pool_in_child) == 0; }();
    (void)registered;
    std::lock_guard<std::mutex> lock(g_pool_lock);
    if (!g_pool) g_pool = new Pool();
    return *g_pool;
}

}  // namespace

void parallel_for_tasks(int num_tasks, int threads, const std::function<void(int)>& fn) {
    Job job;
    job.fn = &fn;
    job.num_tasks = num_tasks;
    pool().run(job, std::min({threads, num_tasks, kMaxPoolThreads}) - 1);
    if (job.failure) std::rethrow_exception(job.failure);
}

int pool_worker_count() { return pool().worker_count(); }

}  // namespace sgg::detail
