// The C ABI across threads and processes: two contexts generating at once on two threads
// give the bytes each gives alone, and a fork() child (a DataLoader worker) forked while
// another thread of the parent is generating generates the parent's bytes, with a context
// of its own and with one the parent made. `make test-tsan` runs this under ThreadSanitizer.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstring>
#include <thread>
#include <vector>

#include "sgmgrasp.h"
#include "test_configs.h"

namespace {

// FNV-1a over every image the sample has and its grasps: its bytes, in one number.
uint64_t sample_hash(const sgg_sample* sample) {
    uint64_t h = 1469598103934665603ull;
    auto mix = [&](const void* data, size_t n) {
        const auto* p = static_cast<const unsigned char*>(data);
        for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
    };
    for (int32_t kind = SGG_IMAGE_LEFT; kind <= SGG_IMAGE_CONFIDENCE; ++kind) {
        sgg_image image{};
        if (sgg_sample_image(sample, kind, &image) != SGG_OK) continue;
        mix(image.data, size_t(image.stride_bytes) * size_t(image.height));
    }
    const sgg_grasp* grasps = nullptr;
    uint32_t count = 0;
    if (sgg_sample_grasps(sample, &grasps, &count) == SGG_OK && count) mix(grasps, count * sizeof(sgg_grasp));
    return h;
}

sgg_config threaded_config() {
    sgg_config c;
    sgg_config_init(&c);
    sgg_test_set_tiny_camera(&c);
    c.max_objects = 2;
    c.threads = 2;
    return c;
}

// Hash of each seed's sample from ctx (0 where generation failed).
std::vector<uint64_t> hashes(sgg_ctx* ctx, const std::vector<uint64_t>& seeds) {
    std::vector<uint64_t> out;
    sgg_sample* sample = sgg_sample_new();
    for (uint64_t seed : seeds) out.push_back(sgg_ctx_generate(ctx, seed, sample) == SGG_OK ? sample_hash(sample) : 0);
    sgg_sample_free(sample);
    return out;
}

// Waits for a child up to 120 s (killing it then); its exit status, or -1.
int wait_for(pid_t child) {
    int status = 0;
    for (int waited_ms = 0; waited_ms < 120000; waited_ms += 10) {
        if (waitpid(child, &status, WNOHANG) == child) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    kill(child, SIGKILL);
    waitpid(child, &status, 0);
    return -1;
}

}  // namespace

TEST(Threads, TwoContextsOnTwoThreadsGiveTheBytesOfEachAlone) {
    const sgg_config c = threaded_config();
    const std::vector<uint64_t> seeds_a = {1, 2, 3}, seeds_b = {11, 12, 13};
    sgg_ctx* a = sgg_ctx_new(&c, nullptr);
    sgg_ctx* b = sgg_ctx_new(&c, nullptr);
    ASSERT_TRUE(a && b) << sgg_last_error();
    const std::vector<uint64_t> alone_a = hashes(a, seeds_a), alone_b = hashes(b, seeds_b);
    std::vector<uint64_t> together_a, together_b;
    std::thread ta([&] { together_a = hashes(a, seeds_a); });
    std::thread tb([&] { together_b = hashes(b, seeds_b); });
    ta.join();
    tb.join();
    EXPECT_EQ(together_a, alone_a);
    EXPECT_EQ(together_b, alone_b);
    for (uint64_t h : alone_a) EXPECT_NE(h, 0u);
    sgg_ctx_free(a);
    sgg_ctx_free(b);
}

TEST(Threads, AChildForkedWhileAnotherThreadGeneratesGeneratesTheParentsBytes) {
    const sgg_config c = threaded_config();
    const std::vector<uint64_t> seeds = {5, 6};
    sgg_ctx* parents = sgg_ctx_new(&c, nullptr);  // idle at the fork, used by the child
    ASSERT_NE(parents, nullptr) << sgg_last_error();
    const std::vector<uint64_t> expected = hashes(parents, seeds);
    sgg_ctx* busy = sgg_ctx_new(&c, nullptr);
    ASSERT_NE(busy, nullptr);
    std::atomic<bool> stop{false};
    std::atomic<int> generated{0};
    std::thread generating([&] {
        sgg_sample* sample = sgg_sample_new();
        for (uint64_t seed = 100; !stop.load(); ++seed) {
            sgg_ctx_generate(busy, seed, sample);
            generated.fetch_add(1);
        }
        sgg_sample_free(sample);
    });
    while (generated.load() == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // Forks at different points of the other thread's generation (the drop's lock, the
    // pool's jobs, the render); each child must finish with the parent's bytes.
    for (int fork_index = 0; fork_index < 4; ++fork_index) {
        std::this_thread::sleep_for(std::chrono::milliseconds(7 * fork_index));
        const pid_t child = fork();
        ASSERT_GE(child, 0);
        if (child == 0) {
            sgg_ctx* own = sgg_ctx_new(&c, nullptr);
            const bool ok = own && hashes(own, seeds) == expected && hashes(parents, seeds) == expected;
            _exit(ok ? 0 : 1);
        }
        EXPECT_EQ(wait_for(child), 0) << "fork " << fork_index << ": the child's bytes differ, or it hung";
    }
    stop = true;
    generating.join();
    EXPECT_EQ(hashes(parents, seeds), expected) << "the parent still generates its bytes";
    sgg_ctx_free(busy);
    sgg_ctx_free(parents);
}
