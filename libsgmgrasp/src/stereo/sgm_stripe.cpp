// One stripe of the SGM: per row, the cost stage, the aggregation stage (with the
// winner-takes-all fused in) and the finish stage, in one top-down sweep (3 and 5
// paths) or two sweeps over a stored S (4, 8 and 16); see sgm.hpp.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>
#include <vector>

#include "stereo/sgm.hpp"
#include "stereo/sgm_geometry.hpp"
#include "stereo/sgm_kernels.hpp"

namespace sgg::detail {
namespace {

// The state of one stripe's sweeps: its rows, the path-row ring, the WTA rows, and
// the kernels of the matcher's instruction set.
class StripeSweep {
public:
    StripeSweep(const SgmParams& p, const SgmKernels& kernels, const SgmFrame& frame, int stripe,
                int num_stripes, StripeBuffers& buf, float* disparity, size_t disparity_stride,
                float* confidence, size_t confidence_stride);

    // 3 and 5 paths: one top-down sweep; the others: top-down, then bottom-up.
    void run() {
        if (bytes_sum_) one_sweep();
        else two_sweeps();
    }

private:
    void set_up_path_rows();
    void set_up_wta();
    const uint8_t* cost_row(int y, uint8_t* dst);
    void p2_along(int y, Direction d, uint8_t* out);
    AggregateRow sweep_row(int y, bool down_sweep, int dirs, const uint8_t* cost);
    void aggregate(const AggregateRow& a) const {
        kernels_.aggregate_row(Dp_, padded_, bytes_sum_, a.num_dirs, a.trail_cost != nullptr)(a);
    }
    template <typename S>
    void reset_wta(const WtaRow<S>& wta, S no_match);
    template <typename S>
    void finish(int y, const S* right_arg);
    void one_sweep();
    void two_sweeps();

    uint8_t* lanes_of_row(size_t row) {
        return slots_begin_ + row * row_bytes_ + kGuardPixels * pixel_stride_;
    }
    uint8_t* ring_row(int dir, int y) { return lanes_of_row(size_t(dir * slots_ + y % slots_)); }

    const SgmParams& p_;
    const SgmKernels& kernels_;
    const SgmFrame& frame_;
    StripeBuffers& buf_;
    float* const disparity_;
    const size_t disparity_stride_;
    float* const confidence_;
    const size_t confidence_stride_;
    const int W_, H_, Dp_, D_, min_d_;
    const size_t w_, right_w_;
    const int out_begin_, out_end_, row_begin_, row_end_;
    const size_t cells_, out_rows_, pixel_stride_, row_bytes_;
    int x_begin_;
    bool padded_, bytes_sum_;
    std::vector<Direction> down_;
    int num_dirs_, slots_;
    uint8_t* slots_begin_ = nullptr;
    uint8_t* zero_row_ = nullptr;
    std::vector<const uint8_t*> left_planes_, right_planes_;
    WtaU8 wta8_{};
    WtaU16 wta16_{};
};

StripeSweep::StripeSweep(const SgmParams& p, const SgmKernels& kernels, const SgmFrame& frame,
                         int stripe, int num_stripes, StripeBuffers& buf, float* disparity,
                         size_t disparity_stride, float* confidence, size_t confidence_stride)
    : p_(p),
      kernels_(kernels),
      frame_(frame),
      buf_(buf),
      disparity_(disparity),
      disparity_stride_(disparity_stride),
      confidence_(confidence),
      confidence_stride_(confidence_stride),
      W_(frame.width),
      H_(frame.height),
      Dp_(frame.padded_d),
      D_(p.num_disparities),
      min_d_(p.min_disparity),
      w_(size_t(frame.width)),
      right_w_(right_row_length(frame.width, p.min_disparity, frame.padded_d)),
      out_begin_(band_begin(stripe, num_stripes, frame.height)),
      out_end_(band_begin(stripe + 1, num_stripes, frame.height)),
      row_begin_(std::max(0, out_begin_ - kSgmWarmupRows)),
      row_end_(std::min(frame.height, out_end_ + kSgmWarmupRows)),
      cells_(w_ * size_t(Dp_)),
      out_rows_(size_t(out_end_ - out_begin_)),
      pixel_stride_(size_t(Dp_) + 64),
      row_bytes_((w_ + 2 * kGuardPixels) * pixel_stride_),
      left_planes_(size_t(frame.census_bytes)),
      right_planes_(size_t(frame.census_bytes)) {
    // Columns left of the first full-range column are invalid unless match_left_strip;
    // the sweeps start kSgmWarmupCols before it so the paths from the left have warmed up.
    x_begin_ = p.match_left_strip ? 0 : std::clamp(min_d_ + D_ - 1 - kSgmWarmupCols, 0, W_);
    padded_ = D_ != Dp_;
    // The single sweep (3 or 5 paths) keeps S in 8 bits, the two-sweep path sets in 16.
    bytes_sum_ = single_sweep(p.paths);
    down_ = downward_directions(p.paths);
    num_dirs_ = int(down_.size());
    slots_ = p.paths == 16 ? 3 : 2;  // path rows y, y - 1 (, y - 2)

    // S of the top-down sweep for the output rows; C is computed per row in each sweep
    // (cheaper than streaming a stored volume through memory twice), and the complete
    // S of one row lands in a row buffer that stays in cache for the WTA.
    // (64-byte aligned, as the streaming stores of the top-down sweep need.)
    buf.sum.resize(bytes_sum_ ? 0 : out_rows_ * cells_);
    buf.cost_row.resize(cells_);
    buf.cost_nibbles.resize(cost_row_nibble_bytes(frame.census_bytes, W_, Dp_));
    if (!bytes_sum_) buf.sum_row.resize(cells_);
    buf.p2.resize(size_t(num_dirs_ + 1) * w_);
    buf.trail_p2.resize(w_);
    buf.pad_mask.assign(size_t(Dp_), 0);
    std::fill(buf.pad_mask.begin() + D_, buf.pad_mask.end(), 0xFF);
    set_up_path_rows();
    set_up_wta();
}

// num_dirs x slots ring rows and one zero row (the predecessor outside the stripe).
// Set up once per geometry: a sweep writes every lane it later reads, except those
// of the guards, the zero row and the columns left of x_begin, which it never writes.
void StripeSweep::set_up_path_rows() {
    const size_t path_row_count = size_t(num_dirs_ * slots_ + 1);
    const std::vector<size_t> geometry = {path_row_count, row_bytes_, size_t(Dp_), w_, size_t(x_begin_)};
    slots_begin_ = buf_.path_rows.data() + kPathRowLead;
    if (buf_.path_rows_geometry != geometry) {
        buf_.path_rows.assign(kPathRowLead + path_row_count * row_bytes_, 0xFF);
        slots_begin_ = buf_.path_rows.data() + kPathRowLead;
        for (size_t r = 0; r < path_row_count; ++r)
            for (size_t px = 0; px < w_ + 2 * kGuardPixels; ++px)
                if (r + 1 == path_row_count || px < kGuardPixels || px >= w_ + kGuardPixels)
                    std::memset(slots_begin_ + r * row_bytes_ + px * pixel_stride_, 0, size_t(Dp_));
        buf_.path_rows_geometry = geometry;
    }
    zero_row_ = lanes_of_row(path_row_count - 1);
}

// The WTA runs inside the aggregation (see WtaRow), in the width of S: 8-bit for the
// single sweep, 16-bit for the two. Its masks: all ones past a pixel's lanes from
// exclude.data() + Dp - lanes on, and around lane i from window.data() + Dp + 1 - i on.
void StripeSweep::set_up_wta() {
    // Row arrays of the WTA, padded for finish_row's blocks (no winner there).
    const size_t padded_w = size_t(round_up(W_, 16));
    buf_.best.assign(padded_w, -1);
    buf_.best_cost.resize(padded_w);
    buf_.second_cost.resize(padded_w);
    buf_.below_cost.resize(padded_w);
    buf_.above_cost.resize(padded_w);
    buf_.right_best.resize(padded_w);
    auto make_wta = [&](auto& exclude, auto& window, auto& right_min, auto& right_arg,
                        const uint16_t* unique_bound) {
        using S = typename std::decay_t<decltype(exclude)>::value_type;
        exclude.assign(size_t(2 * Dp_), 0);
        std::fill(exclude.begin() + Dp_, exclude.end(), S(~S(0)));
        window.assign(size_t(2 * Dp_ + 3), 0);
        std::fill(window.begin() + Dp_, window.begin() + Dp_ + 3, S(~S(0)));
        right_min.resize(right_w_);
        right_arg.resize(right_w_);
        return WtaRow<S>{W_, D_, min_d_, p_.match_left_strip, exclude.data(), window.data(),
                         right_min.data(), right_arg.data(), buf_.best.data(),
                         buf_.best_cost.data(), buf_.second_cost.data(), buf_.below_cost.data(),
                         buf_.above_cost.data(), unique_bound};
    };
    if (!bytes_sum_) {
        wta16_ = make_wta(buf_.exclude16, buf_.window16, buf_.right_min, buf_.right_arg, nullptr);
        return;
    }
    // The smallest second best that passes the uniqueness test for each best S (the
    // same float comparison as finish_row's; 256: none; 0 without the test).
    // The bound never decreases with the best S, so one scan finds them all.
    buf_.unique_bound.resize(256);
    int bound = 0;
    for (int best = 0; best < 256; ++best) {
        if (p_.uniqueness_ratio > 0.0f)
            while (bound < 256 && float(best) > (1.0f - p_.uniqueness_ratio) * float(bound)) ++bound;
        buf_.unique_bound[size_t(best)] = uint16_t(bound);
    }
    wta8_ = make_wta(buf_.exclude, buf_.window, buf_.right_min8, buf_.right_arg8,
                     confidence_ ? nullptr : buf_.unique_bound.data());
}

// The cost stage: C of row y at the columns [x_begin, W) into dst.
const uint8_t* StripeSweep::cost_row(int y, uint8_t* dst) {
    const SgmFrame& f = frame_;
    for (int k = 0; k < f.census_bytes; ++k) {
        left_planes_[k] = &f.left_planes[(size_t(k) * H_ + y) * w_];
        right_planes_[k] = &f.right_planes[(size_t(k) * H_ + y) * right_w_];
    }
    const bool bt = p_.bt_weight > 0.0f;
    const size_t li = bt ? size_t(y) * w_ : 0, ri = bt ? size_t(y) * right_w_ : 0;
    CostRowArgs a{left_planes_.data(), right_planes_.data(), f.census_bytes,
                  bt ? f.left_image + size_t(y) * f.left_image_stride : nullptr,
                  bt ? &f.left_bt_min[li] : nullptr, bt ? &f.left_bt_max[li] : nullptr,
                  bt ? &f.right_grey_rev[ri] : nullptr, bt ? &f.right_bt_min_rev[ri] : nullptr,
                  bt ? &f.right_bt_max_rev[ri] : nullptr,
                  bt ? int(std::lround(p_.bt_weight * 16.0f)) : 0, x_begin_, W_, min_d_, Dp_, dst,
                  buf_.cost_nibbles.data()};
    kernels_.cost_row(a);
    // Disparities whose right pixel is outside the image get the maximum cost,
    // padding lanes 255 (their L then saturates and never wins).
    for (int x = x_begin_; x < W_; ++x) {
        uint8_t* c = dst + size_t(x) * Dp_;
        const int first_outside = std::max(0, x - min_d_ + 1);
        if (first_outside < D_) std::memset(c + first_outside, kSgmMaxCost, size_t(D_ - first_outside));
        if (padded_) std::memset(c + D_, 0xFF, size_t(Dp_ - D_));
    }
    return dst;
}

// P2 at the columns [x_begin, W) of row y along direction d (predecessor
// (x - dx, y - dy)); plain P2 where the predecessor lies outside the sweep.
void StripeSweep::p2_along(int y, Direction d, uint8_t* out) {
    const int py = y - d.dy;
    // Columns whose predecessor column is inside the image.
    const int lo = std::max(x_begin_, d.dx), hi = std::min(W_, W_ + d.dx);
    if (!p_.p2_adaptive || py < row_begin_ || py >= row_end_ || lo >= hi) {
        std::memset(out + x_begin_, p_.p2, size_t(W_ - x_begin_));
        return;
    }
    std::memset(out + x_begin_, p_.p2, size_t(lo - x_begin_));
    std::memset(out + hi, p_.p2, size_t(W_ - hi));
    const uint8_t* grey = frame_.left_image;
    const size_t stride = frame_.left_image_stride;
    kernels_.adaptive_p2_row(grey + size_t(y) * stride + lo, grey + size_t(py) * stride + (lo - d.dx),
                             hi - lo, p_.p1, p_.p2, out + lo);
}

// One row of a sweep for the aggregation stage: the horizontal path (left to right
// when down_sweep, else right to left) and the first `dirs` non-horizontal paths of
// that sweep, their predecessor rows and their P2; what the row adds to S, a trailing
// path and the WTA are the caller's to set.
AggregateRow StripeSweep::sweep_row(int y, bool down_sweep, int dirs, const uint8_t* cost) {
    // P2 of the non-horizontal paths and (at index dirs) the horizontal one.
    for (int k = 0; k <= dirs; ++k) {
        const Direction d = k < dirs ? Direction{down_[k].dx, down_sweep ? down_[k].dy : -down_[k].dy}
                                     : Direction{down_sweep ? 1 : -1, 0};
        p2_along(y, d, &buf_.p2[size_t(k) * w_]);
    }
    AggregateRow a{};
    a.cost = cost;
    a.x_begin = x_begin_;
    a.width = W_;
    a.pixel_stride = pixel_stride_;
    a.num_dirs = dirs;
    for (int k = 0; k < dirs; ++k) {
        const int py = down_sweep ? y - down_[k].dy : y + down_[k].dy;
        a.pred[k] = py >= row_begin_ && py < row_end_ ? ring_row(k, py) : zero_row_;
        a.pred_dx[k] = down_[k].dx;
        a.out[k] = ring_row(k, y);
    }
    for (int k = 0; k <= dirs; ++k) a.p2[k] = &buf_.p2[size_t(k) * w_];
    a.p1 = p_.p1;
    a.reverse = !down_sweep;
    a.sum_mode = SumMode::kNone;
    a.pad_mask = buf_.pad_mask.data();
    a.trail_p2 = buf_.trail_p2.data();
    return a;
}

// Before the aggregation call that completes a row's S: no right-image match yet.
template <typename S>
void StripeSweep::reset_wta(const WtaRow<S>& wta, S no_match) {
    std::fill_n(wta.right_min, right_w_, no_match);
    std::fill_n(wta.right_arg, right_w_, S(0));
    std::fill(buf_.best.begin(), buf_.best.begin() + x_begin_, int16_t(-1));
}

// The finish stage: uniqueness, sub-pixel and left-right check of output row y from
// its WTA; the right image's winners are uint16_t or, for the single sweep, uint8_t.
template <typename S>
void StripeSweep::finish(int y, const S* right_arg) {
    for (int x = 0; x < W_; ++x) {
        const int i = buf_.best[x];
        buf_.right_best[x] = i >= 0 ? int16_t(right_arg[size_t(W_ - 1 - (x - min_d_ - i))]) : int16_t(0);
    }
    const FinishRow a{buf_.best.data(), buf_.best_cost.data(), buf_.second_cost.data(),
                      buf_.below_cost.data(), buf_.above_cost.data(), buf_.right_best.data(),
                      W_, min_d_, D_, p_.uniqueness_ratio, p_.lr_check, p_.lr_max_diff, p_.subpixel,
                      disparity_ + size_t(y) * disparity_stride_,
                      confidence_ ? confidence_ + size_t(y) * confidence_stride_ : nullptr};
    kernels_.finish_row(a);
}

// One top-down sweep: left to right and the paths from above (one or three); the
// right to left path of each output row runs fused with the next row's, and S
// never leaves the two row buffers.
void StripeSweep::one_sweep() {
    buf_.cost_row.resize(2 * cells_);
    buf_.sum_row8.resize(2 * cells_);
    auto cost_of = [&](int y) { return buf_.cost_row.data() + size_t(y & 1) * cells_; };
    auto sum_of = [&](int y) { return buf_.sum_row8.data() + size_t(y & 1) * cells_; };
    for (int y = row_begin_; y < out_end_; ++y) {
        const bool output = y >= out_begin_;
        const bool trail = y - 1 >= out_begin_;
        if (trail) {
            p2_along(y - 1, Direction{-1, 0}, buf_.trail_p2.data());
            reset_wta(wta8_, uint8_t(0xFF));
        }
        AggregateRow a = sweep_row(y, true, num_dirs_, cost_row(y, cost_of(y)));
        a.sum_mode = output ? SumMode::kStore : SumMode::kNone;
        a.sum = sum_of(y);
        if (trail) {
            a.trail_cost = cost_of(y - 1);
            a.trail_sum = sum_of(y - 1);
            a.wta = &wta8_;
        }
        aggregate(a);
        if (trail) finish(y - 1, buf_.right_arg8.data());
    }
    // The last output row's right to left path, alone.
    const int last = out_end_ - 1;
    reset_wta(wta8_, uint8_t(0xFF));
    AggregateRow a = sweep_row(last, false, 0, cost_of(last));
    a.sum_mode = SumMode::kAdd;
    a.sum = sum_of(last);
    a.sum_in = sum_of(last);
    a.wta = &wta8_;
    aggregate(a);
    finish(last, buf_.right_arg8.data());
}

// Top-down from the first warm-up row to the last output row, storing S_down of the
// output rows; then bottom-up from the last warm-up row, after which each output
// row's S is complete.
void StripeSweep::two_sweeps() {
    uint16_t* const sum_base = buf_.sum.data();
    auto sum_down = [&](int y) { return sum_base + size_t(y - out_begin_) * cells_; };
    for (int y = row_begin_; y < out_end_; ++y) {
        const bool output = y >= out_begin_;
        AggregateRow a = sweep_row(y, true, num_dirs_, cost_row(y, buf_.cost_row.data()));
        a.sum_mode = output ? SumMode::kStream : SumMode::kNone;
        a.sum = output ? sum_down(y) : nullptr;
        aggregate(a);
    }
    for (int y = row_end_ - 1; y >= out_begin_; --y) {
        const bool output = y < out_end_;
        if (output) reset_wta(wta16_, kNoRightMatch);
        AggregateRow a = sweep_row(y, false, num_dirs_, cost_row(y, buf_.cost_row.data()));
        a.sum_mode = output ? SumMode::kAdd : SumMode::kNone;
        a.sum = buf_.sum_row.data();
        a.sum_in = output ? sum_down(y) : nullptr;
        a.wta16 = output ? &wta16_ : nullptr;
        aggregate(a);
        if (output) finish(y, buf_.right_arg.data());
    }
}

}  // namespace

void SgmMatcher::run_stripe(int stripe, int num_stripes, StripeBuffers& buf, float* disparity,
                            size_t disparity_stride, float* confidence, size_t confidence_stride) {
    StripeSweep(params_, *kernels_, frame_, stripe, num_stripes, buf, disparity, disparity_stride,
                confidence, confidence_stride)
        .run();
}

}  // namespace sgg::detail
