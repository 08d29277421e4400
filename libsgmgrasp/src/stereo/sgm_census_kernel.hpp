// SGM stage: the census transform into byte-planes, written once against the vector
// traits V.
// NOT an ordinary header: sgm_isa_portable.cpp, sgm_isa_avx2.cpp and sgm_isa_avx512.cpp
// each include it once, inside their instruction set's namespace (which defines the
// vector traits `V`, see sgm_lanes_portable.hpp) and, for the SIMD ones, inside its
// `#pragma GCC target(...)` region, so every function here is compiled for that
// instruction set. Hence no include guard and no includes: the including file has them.

// Census byte-planes of rows [y_begin, y_end) (see census_byte_planes in sgm.hpp),
// kLanes pixels at a time: the 8 comparisons of one plane accumulate in a register.
void census_planes(const uint8_t* image, size_t stride, int width, int height, int cw,
                   int ch, int y_begin, int y_end, bool reverse, size_t plane_row_length,
                   uint8_t* planes, size_t plane_size) {
    using T = typename V::T;
    const int rx = cw / 2, ry = ch / 2;
    const int blocks = (width + V::kLanes - 1) / V::kLanes;
    const size_t block_w = size_t(blocks) * V::kLanes;
    // Replicate-padded rows (plus slack for the last block's loads) and the planes of
    // one row, block_w bytes each.
    const size_t padded_w = block_w + 2 * size_t(rx);
    const int num_planes = (cw * ch - 1 + 7) / 8;
    std::vector<uint8_t> row_buf(padded_w * size_t(ch) + block_w * size_t(num_planes));
    uint8_t* const bits = row_buf.data() + padded_w * size_t(ch);
    // A ring of ch padded rows: image row sy lives in slot sy % ch, so each output row
    // pads one new image row (clamped rows repeat at the borders).
    std::vector<const uint8_t*> rows(ch);
    std::vector<int> slot_row(size_t(ch), -1);
    auto padded_row = [&](int sy) {
        uint8_t* dst = row_buf.data() + size_t(sy % ch) * padded_w;
        if (slot_row[size_t(sy % ch)] != sy) {
            const uint8_t* src = image + size_t(sy) * stride;
            std::memset(dst, src[0], size_t(rx));
            std::memcpy(dst + rx, src, size_t(width));
            std::memset(dst + rx + width, src[width - 1], padded_w - size_t(rx) - size_t(width));
            slot_row[size_t(sy % ch)] = sy;
        }
        return static_cast<const uint8_t*>(dst);
    };
    // Neighbour n (raster order, centre skipped) at window row / column (n_row, n_col);
    // each row, its pixels start at neighbour_row[n] + n_col[n].
    const int neighbours = cw * ch - 1;
    std::vector<int> n_row, n_col;
    for (int wy = 0; wy < ch; ++wy)
        for (int wx = 0; wx < cw; ++wx)
            if (wy != ry || wx != rx) n_row.push_back(wy), n_col.push_back(wx);
    std::vector<const uint8_t*> neighbour_row(static_cast<size_t>(neighbours));
    T bit[8];
    for (int b = 0; b < 8; ++b) bit[b] = V::set1(uint8_t(1u << b));
    for (int y = y_begin; y < y_end; ++y) {
        for (int r = 0; r < ch; ++r) rows[r] = padded_row(std::clamp(y - ry + r, 0, height - 1));
        for (int n = 0; n < neighbours; ++n) neighbour_row[size_t(n)] = rows[n_row[n]] + n_col[n];
        const uint8_t* const* neighbour_px = neighbour_row.data();
        for (int b = 0; b < blocks; ++b) {
            const size_t x0 = size_t(b) * V::kLanes;
            const T centre = V::load(rows[ry] + rx + x0);
            for (int k = 0; k < num_planes; ++k) {
                const int n0 = 8 * k, count = std::min(8, neighbours - n0);
                T acc = V::set1(0);
                if (count == 8) {  // whole planes unrolled: the bits stay in registers
#pragma GCC unroll 8
                    for (int i = 0; i < 8; ++i)
                        acc = V::set_where_less(acc, V::load(neighbour_px[n0 + i] + x0), centre, bit[i]);
                } else {
                    for (int i = 0; i < count; ++i)
                        acc = V::set_where_less(acc, V::load(neighbour_px[n0 + i] + x0), centre, bit[i]);
                }
                // Left planes: whole blocks straight into the output row.
                uint8_t* out = planes + size_t(k) * plane_size + size_t(y) * plane_row_length + x0;
                if (!reverse && int(x0) + V::kLanes <= width) V::store(out, acc);
                else V::store(bits + size_t(k) * block_w + x0, acc);
            }
        }
        for (int k = 0; k < num_planes; ++k) {
            const uint8_t* src = bits + size_t(k) * block_w;
            uint8_t* out = planes + size_t(k) * plane_size + size_t(y) * plane_row_length;
            if (!reverse) {
                const size_t whole = size_t(width) / V::kLanes * V::kLanes;  // stored already
                std::memcpy(out + whole, src + whole, size_t(width) - whole);
                continue;
            }
            // Whole reversed blocks from the right end; the leftover head pixel by pixel.
            int x = 0;
            for (; x + V::kLanes <= width; x += V::kLanes)
                V::store(out + (width - x - V::kLanes), V::reverse(V::load(src + x)));
            for (; x < width; ++x) out[width - 1 - x] = src[x];
        }
    }
}
