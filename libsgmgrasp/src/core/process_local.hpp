// State that belongs to one process: a lock, the worker pool. A fork() child (a DataLoader
// worker) has only the thread that forked; a mutex another thread held at the fork stays
// locked for ever there, and a pool's workers do not exist. So a ProcessLocal<T> never hands
// the child what the parent made: the child's first get() makes a T of its own, and the
// parent's is left untouched (not unlocked, not destroyed, still reachable).
#pragma once

#include <atomic>
#include <cstdint>

namespace sgg::detail {

// How many fork()s lie between the first process and this one (a pthread_atfork child
// handler counts them; it only increments an atomic, which the child may do).
uint64_t fork_generation();

template <typename T>
class ProcessLocal {
public:
    constexpr ProcessLocal() = default;
    ProcessLocal(const ProcessLocal&) = delete;
    ProcessLocal& operator=(const ProcessLocal&) = delete;

    // This process's T, made on the first call in this process. Threads may call it at once.
    T& get() {
        const uint64_t generation = fork_generation();
        Entry* current = current_.load(std::memory_order_acquire);
        if (current && current->generation == generation) return current->value;
        auto* fresh = new Entry(generation);
        for (;;) {
            fresh->inherited = current;
            if (current_.compare_exchange_weak(current, fresh, std::memory_order_acq_rel, std::memory_order_acquire))
                return fresh->value;
            if (current && current->generation == generation) {  // another thread of this process won
                delete fresh;
                return current->value;
            }
        }
    }

private:
    struct Entry {
        explicit Entry(uint64_t g) : generation(g) {}
        const uint64_t generation;
        T value;
        const Entry* inherited = nullptr;  // the parent's, kept reachable and never touched
    };
    // Never destroyed: a static ProcessLocal's entries live until the process ends (a
    // destructor at exit() would race with threads still using them).
    std::atomic<Entry*> current_{nullptr};
};

}  // namespace sgg::detail
