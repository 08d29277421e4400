// SGM stage: the small-segment filter (rc_visard's "seg"), on the whole image after the
// stripes (segments cross the stripe seams).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "core/parallel.hpp"
#include "stereo/sgm.hpp"
#include "stereo/sgm_geometry.hpp"

namespace sgg::detail {

// Invalidates the 4-connected segments (neighbours connect when both are valid and
// differ by <= max_diff) that have fewer than min_size pixels.
//
// Bands of rows are labelled in parallel: a row-major scan gives each pixel a
// provisional label (its left or upper neighbour's when connected, a new one
// otherwise, from the band's own range, which starts at its first pixel index + 1),
// merging the two labels when both neighbours connect (union-find; the larger root is
// linked below the smaller, so parent[l] <= l always), and counts the pixels of each
// label run by run (one increment per pixel would chain through memory). The band
// seams are then merged, every label resolved to its root in one forward pass, the
// counts added up per root, and each label marked for removal or not; then the
// small segments are cleared band by band. The segments, and so the result, do not
// depend on the band split.
void remove_small_segments(float* disparity, size_t stride, float* confidence,
                           size_t confidence_stride, int width, int height, int min_size,
                           float max_diff, int threads, SegmentBuffers& buffers) {
    std::vector<int32_t>& labels = buffers.labels;
    std::vector<int32_t>& parent = buffers.parent;
    std::vector<int32_t>& used = buffers.used;
    std::vector<int32_t>& count = buffers.count;
    const size_t w = size_t(width), n = w * size_t(height);
    const int bands = stripe_count(height);
    auto first_row = [&](int b) { return band_begin(b, bands, height); };
    auto first_label = [&](int b) { return int32_t(size_t(first_row(b)) * w) + 1; };
    labels.resize(n);
    parent.resize(n + 1);
    used.resize(size_t(bands));  // labels used by band b: [first_label(b), used[b])
    count.resize(n + 1);
    parent[0] = 0;  // label 0: invalid pixel
    auto root = [&](int32_t l) {
        while (parent[l] != l) l = parent[l] = parent[parent[l]];  // path halving
        return l;
    };
    auto join = [&](int32_t a, int32_t b) {
        a = root(a), b = root(b);
        if (a != b) parent[std::max(a, b)] = std::min(a, b);
    };
    auto connected = [&](float a, float b) { return std::fabs(a - b) <= max_diff; };

    parallel_for(bands, threads, [&](int b) {
        const int y0 = first_row(b), y1 = first_row(b + 1);
        int32_t next = first_label(b);
        int32_t* const size = count.data();
        for (int y = y0; y < y1; ++y) {
            const float* row = disparity + size_t(y) * stride;
            const float* up = y > y0 ? row - stride : nullptr;
            int32_t* label = &labels[size_t(y) * w];
            const int32_t* label_up = up ? label - w : nullptr;
            int32_t run_label = 0, run_length = 0;  // the current run of one label
            for (int x = 0; x < width; ++x) {
                const float v = row[x];
                const bool left = x > 0 && label[x - 1] != 0 && connected(row[x - 1], v);
                if (v != 0.0f && left) {
                    label[x] = label[x - 1];
                    ++run_length;
                    if (up && label_up[x] != 0 && label_up[x] != label[x] && connected(up[x], v))
                        join(label[x], label_up[x]);
                    continue;
                }
                if (run_label != 0) size[run_label] += run_length;
                run_length = 1;
                if (v == 0.0f) {
                    label[x] = 0;
                } else if (up && label_up[x] != 0 && connected(up[x], v)) {
                    label[x] = label_up[x];
                } else {
                    parent[next] = next;
                    size[next] = 0;
                    label[x] = next++;
                }
                run_label = label[x];
            }
            if (run_label != 0) size[run_label] += run_length;
        }
        used[size_t(b)] = next;
    });
    for (int b = 1; b < bands; ++b) {
        const int y = first_row(b);
        const float* row = disparity + size_t(y) * stride;
        const int32_t* label = &labels[size_t(y) * w];
        for (int x = 0; x < width; ++x)
            if (label[x] != 0 && label[x - int(w)] != 0 && connected(row[x - stride], row[x]))
                join(label[x], label[x - int(w)]);
    }
    // Labels ascend with the bands and parent[l] <= l, so one forward pass leaves every
    // label pointing at its root; then each root collects the counts of its labels.
    for (int b = 0; b < bands; ++b)
        for (int32_t l = first_label(b); l < used[size_t(b)]; ++l) {
            parent[l] = parent[parent[l]];
            if (parent[l] != l) count[parent[l]] += count[l];
        }
    // parent[] is not needed as such any more: it now says, per label, whether its
    // segment is removed (1) or kept (0; label 0, the invalid pixels, too).
    for (int b = 0; b < bands; ++b)
        for (int32_t l = first_label(b); l < used[size_t(b)]; ++l)
            parent[l] = count[parent[l]] < min_size;
    parallel_for(bands, threads, [&](int b) {
        for (int y = first_row(b); y < first_row(b + 1); ++y) {
            float* row = disparity + size_t(y) * stride;
            float* conf = confidence ? confidence + size_t(y) * confidence_stride : nullptr;
            const int32_t* label = &labels[size_t(y) * w];
            for (int x = 0; x < width; ++x) {
                if (!parent[label[x]]) continue;
                row[x] = 0.0f;
                if (conf) conf[x] = 0.0f;
            }
        }
    });
}

void remove_small_segments(std::vector<float>& disparity, int width, int height, int min_size,
                           float max_diff, int threads) {
    SegmentBuffers buffers;
    remove_small_segments(disparity.data(), size_t(width), nullptr, 0, width, height, min_size,
                          max_diff, threads, buffers);
}

}  // namespace sgg::detail
