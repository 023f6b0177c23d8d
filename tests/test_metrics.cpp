// Tests of the metrics (libstm/src/metrics.c; definitions in ../shared/METRICS.md).
//
// The library is compared with a deliberately naive reference written separately from
// METRICS.md: edges in a std::set, neighbourhoods as std::set, every sum a brute-force
// loop in long double.  The property tests use inputs whose answer is known in closed
// form (exactly representable coordinates where float rounding would blur it).
#include <catch2/catch.hpp>

#include "stm.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <random>
#include <set>
#include <utility>
#include <vector>

namespace {

// Cells in the layout of stm_encoder_set_mesh; empty `types` stands for NULL.
struct Mesh {
    uint32_t num_vertices = 0;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0};
    std::vector<uint32_t> points;

    size_t num_cells() const { return offsets.size() - 1; }
    const uint8_t *types_or_null() const { return types.empty() ? nullptr : types.data(); }
    void add(std::vector<uint32_t> cell, uint8_t type = 0)
    {
        points.insert(points.end(), cell.begin(), cell.end());
        offsets.push_back((uint32_t)points.size());
        if (type)
            types.push_back(type);
    }
};

// n x n vertices, two triangles per square, cell types NULL.
Mesh triangle_grid(uint32_t n)
{
    Mesh m;
    m.num_vertices = n * n;
    for (uint32_t i = 0; i + 1 < n; i++)
        for (uint32_t j = 0; j + 1 < n; j++) {
            uint32_t a = i * n + j, b = a + 1, c = a + n, d = c + 1;
            m.add({a, b, d});
            m.add({a, d, c});
        }
    return m;
}

// n x n vertices as explicit quads, plus `extra` isolated vertices after them.
Mesh quad_grid(uint32_t n, uint32_t extra)
{
    Mesh m;
    m.num_vertices = n * n + extra;
    for (uint32_t i = 0; i + 1 < n; i++)
        for (uint32_t j = 0; j + 1 < n; j++) {
            uint32_t a = i * n + j;
            m.add({a, a + 1, a + n + 1, a + n}, STM_CELL_QUAD);
        }
    return m;
}

// A wavy sheet over an n x n grid (then `extra` loose points), moving rigidly and
// deforming over the frames, with random jitter so that no frame is a perfect grid.
std::vector<float> wavy_sheet(uint32_t n, uint32_t extra, uint32_t frames, std::mt19937 &rng)
{
    std::uniform_real_distribution<float> jitter(-0.05f, 0.05f);
    uint32_t v_count = n * n + extra;
    std::vector<float> xyz((size_t)3 * v_count * frames);
    for (uint32_t f = 0; f < frames; f++)
        for (uint32_t v = 0; v < v_count; v++) {
            double i = v / n, j = v % n;
            float *p = &xyz[((size_t)f * v_count + v) * 3];
            p[0] = (float)(0.5 * i + 0.1 * f) + jitter(rng);
            p[1] = (float)(0.5 * j - 0.05 * f) + jitter(rng);
            p[2] = (float)(0.4 * std::sin(0.7 * i + 0.3 * f) * std::cos(0.5 * j)) + jitter(rng);
        }
    return xyz;
}

std::vector<float> perturbed(const std::vector<float> &xyz, float amplitude, std::mt19937 &rng)
{
    std::uniform_real_distribution<float> noise(-amplitude, amplitude);
    std::vector<float> out(xyz);
    for (float &c : out)
        c += noise(rng);
    return out;
}

// ----------------------------------------------------------------------------------
// The naive reference, straight from METRICS.md.
// ----------------------------------------------------------------------------------
namespace reference {

using real = long double;

const float *vertex(const std::vector<float> &xyz, uint32_t V, size_t f, uint32_t v)
{
    return &xyz[((size_t)f * V + v) * 3];
}

real dist(const float *p, const float *q)
{
    real s = 0;
    for (int k = 0; k < 3; k++)
        s += ((real)p[k] - q[k]) * ((real)p[k] - q[k]);
    return std::sqrt(s);
}

real kg(uint32_t V, size_t F, const std::vector<float> &A, const std::vector<float> &B)
{
    real num = 0, den = 0;
    for (size_t f = 0; f < F; f++) {
        for (int k = 0; k < 3; k++) {
            real centroid = 0;
            for (uint32_t v = 0; v < V; v++)
                centroid += vertex(A, V, f, v)[k];
            centroid /= V;
            for (uint32_t v = 0; v < V; v++) {
                real a = vertex(A, V, f, v)[k], b = vertex(B, V, f, v)[k];
                num += (a - b) * (a - b);
                den += (a - centroid) * (a - centroid);
            }
        }
    }
    return 100 * std::sqrt(num) / std::sqrt(den);
}

void max_error(const std::vector<float> &A, const std::vector<float> &B, real *worst,
               real *diagonal)
{
    real lo[3], hi[3];
    for (int k = 0; k < 3; k++)
        lo[k] = hi[k] = A[k];
    *worst = 0;
    for (size_t i = 0; i < A.size(); i++) {
        *worst = std::max(*worst, std::fabs((real)A[i] - (real)B[i]));
        lo[i % 3] = std::min(lo[i % 3], (real)A[i]);
        hi[i % 3] = std::max(hi[i % 3], (real)A[i]);
    }
    real d2 = 0;
    for (int k = 0; k < 3; k++)
        d2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    *diagonal = std::sqrt(d2);
}

struct Sted {
    real sted, spatial, temporal;
};

// Edges of polygons and lines only: the closed boundary of every cell.
Sted sted(const Mesh &mesh, size_t F, const std::vector<float> &A, const std::vector<float> &B)
{
    const uint32_t V = mesh.num_vertices;
    std::set<std::pair<uint32_t, uint32_t>> edge_set;
    for (size_t c = 0; c < mesh.num_cells(); c++) {
        uint32_t first = mesh.offsets[c], n = mesh.offsets[c + 1] - first;
        for (uint32_t i = 0; i < n; i++) {
            uint32_t a = mesh.points[first + i], b = mesh.points[first + (i + 1) % n];
            if (a != b)
                edge_set.insert({std::min(a, b), std::max(a, b)});
        }
    }
    std::vector<std::pair<uint32_t, uint32_t>> edges(edge_set.begin(), edge_set.end());

    // S = v and its neighbours (width 1); N(v) = edges touching S.
    std::vector<std::set<size_t>> N(V);
    for (uint32_t v = 0; v < V; v++) {
        std::set<uint32_t> S{v};
        for (const auto &e : edges) {
            if (e.first == v)
                S.insert(e.second);
            if (e.second == v)
                S.insert(e.first);
        }
        for (size_t e = 0; e < edges.size(); e++)
            if (S.count(edges[e].first) || S.count(edges[e].second))
                N[v].insert(e);
    }

    real spatial = 0;
    for (size_t f = 0; f < F; f++) {
        for (uint32_t v = 0; v < V; v++) {
            real sum_l = 0, sum_led = 0;
            std::vector<std::pair<real, real>> l_ed; // (weight, ed)
            for (size_t e : N[v]) {
                real l = dist(vertex(A, V, f, edges[e].first), vertex(A, V, f, edges[e].second));
                real ld = dist(vertex(B, V, f, edges[e].first), vertex(B, V, f, edges[e].second));
                real ed = l == 0 ? 0 : (l - ld) / l;
                l_ed.push_back({l, ed});
                sum_l += l;
                sum_led += l * ed;
            }
            if (sum_l == 0)
                continue;
            real mu = sum_led / sum_l, var = 0;
            for (const auto &p : l_ed)
                var += p.first * (p.second - mu) * (p.second - mu);
            spatial += std::sqrt(var / sum_l);
        }
    }
    spatial /= (real)V * F;

    real temporal = 0;
    if (F > 1) {
        real D = 0;
        for (uint32_t i = 0; i < V; i++)
            for (uint32_t j = 0; j < V; j++)
                D = std::max(D, dist(vertex(A, V, 0, i), vertex(A, V, 0, j)));
        const real dt = 0.0003L;
        auto lt = [&](const std::vector<float> &X, uint32_t v, size_t f) {
            real d = dist(vertex(X, V, f, v), vertex(X, V, f - 1, v));
            return std::sqrt(d * d / (D * D) + dt * dt);
        };
        for (size_t f = 1; f < F; f++) {
            for (uint32_t v = 0; v < V; v++) {
                real sum = 0;
                int count = 0;
                for (size_t g = 1; g <= F - 1; g++) {
                    if ((long)f - 5 < (long)g && (long)g <= (long)f + 5) {
                        sum += lt(A, v, g);
                        count++;
                    }
                }
                temporal += std::fabs(lt(B, v, f) - lt(A, v, f)) / (sum / count);
            }
        }
        temporal /= (real)V * (F - 1);
    }
    const real c = 9.144e-05L;
    return {std::sqrt(spatial * spatial + c * c * temporal * temporal), spatial, temporal};
}

} // namespace reference

struct StedResult {
    stm_status status;
    double sted, spatial, temporal;
};

StedResult library_sted(const Mesh &mesh, uint64_t F, const std::vector<float> &A,
                        const std::vector<float> &B, const stm_allocator *allocator = nullptr)
{
    StedResult r{STM_OK, -1, -1, -1};
    r.status = stm_metric_sted(mesh.num_vertices, F, A.data(), B.data(), mesh.num_cells(),
                               mesh.types_or_null(), mesh.offsets.data(), mesh.points.data(),
                               allocator, &r.sted, &r.spatial, &r.temporal);
    return r;
}

void require_matches_reference(const Mesh &mesh, uint32_t F, const std::vector<float> &A,
                               const std::vector<float> &B)
{
    StedResult lib = library_sted(mesh, F, A, B);
    reference::Sted ref = reference::sted(mesh, F, A, B);
    REQUIRE(lib.status == STM_OK);
    REQUIRE(ref.spatial > 0);
    REQUIRE(ref.temporal > 0);
    CHECK(lib.spatial == Approx((double)ref.spatial).epsilon(1e-9));
    CHECK(lib.temporal == Approx((double)ref.temporal).epsilon(1e-9));
    CHECK(lib.sted == Approx((double)ref.sted).epsilon(1e-9));
}

// Counts live blocks; fails the allocation numbered `fail_at` (0-based), if any.
struct CountingAllocator {
    long calls = 0;
    long live = 0;
    long fail_at = -1;
};

void *counting_alloc(void *opaque, size_t size)
{
    auto *c = static_cast<CountingAllocator *>(opaque);
    if (c->calls++ == c->fail_at)
        return nullptr;
    void *p = std::malloc(size ? size : 1);
    if (p)
        c->live++;
    return p;
}

void counting_free(void *opaque, void *ptr)
{
    auto *c = static_cast<CountingAllocator *>(opaque);
    if (ptr) {
        c->live--;
        std::free(ptr);
    }
}

} // namespace

// ----------------------------------------------------------------------------------
// Agreement with the naive reference
// ----------------------------------------------------------------------------------

TEST_CASE("KG error matches the naive reference on a perturbed animation", "[metrics]")
{
    std::mt19937 rng(1);
    const uint32_t n = 6, F = 16;
    std::vector<float> A = wavy_sheet(n, 0, F, rng), B = perturbed(A, 0.01f, rng);
    double kg = -1;
    REQUIRE(stm_metric_kg_error(n * n, F, A.data(), B.data(), &kg) == STM_OK);
    CHECK(kg == Approx((double)reference::kg(n * n, F, A, B)).epsilon(1e-9));
}

TEST_CASE("max error and bounding-box diagonal match the naive reference", "[metrics]")
{
    std::mt19937 rng(2);
    const uint32_t n = 6, F = 16;
    std::vector<float> A = wavy_sheet(n, 0, F, rng), B = perturbed(A, 0.01f, rng);
    double worst = -1, diagonal = -1;
    reference::real ref_worst, ref_diagonal;
    reference::max_error(A, B, &ref_worst, &ref_diagonal);
    REQUIRE(stm_metric_max_error(n * n, F, A.data(), B.data(), &worst, &diagonal) == STM_OK);
    CHECK(worst == Approx((double)ref_worst).epsilon(1e-12));
    CHECK(diagonal == Approx((double)ref_diagonal).epsilon(1e-12));
}

TEST_CASE("STED matches the naive reference on a perturbed triangle grid", "[metrics]")
{
    std::mt19937 rng(3);
    const uint32_t n = 6, F = 16; // F > 2 * 5 + 1: windows clipped at both ends and whole
    Mesh mesh = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, 0, F, rng), B = perturbed(A, 0.01f, rng);
    require_matches_reference(mesh, F, A, B);
}

TEST_CASE("STED matches the naive reference with quads and lines and a zero-length edge "
          "and isolated vertices",
          "[metrics]")
{
    std::mt19937 rng(4);
    const uint32_t n = 6, extra = 2, F = 12;
    Mesh mesh = quad_grid(n, extra);
    mesh.add({0, n * n - 1}, STM_CELL_LINE); // a long edge across the sheet
    std::vector<float> A = wavy_sheet(n, extra, F, rng), B = perturbed(A, 0.02f, rng);
    // Frame 3: vertex 1 collapses onto vertex 0, so edge (0, 1) has length 0 there.
    const size_t V = mesh.num_vertices;
    for (int k = 0; k < 3; k++)
        A[(3 * V + 1) * 3 + k] = A[(3 * V + 0) * 3 + k];
    require_matches_reference(mesh, F, A, B);
}

TEST_CASE("STED point-set diameter stays exact on round and elongated shapes",
          "[metrics]")
{
    // The diameter search prunes pairs; shapes near a sphere prune little, elongated
    // ones prune nearly all.  Both must give the brute-force diameter.
    std::mt19937 rng(5);
    const uint32_t n = 20, F = 3;
    Mesh mesh = triangle_grid(n);
    for (int elongated = 0; elongated < 2; elongated++) {
        std::vector<float> A((size_t)3 * n * n * F);
        for (uint32_t f = 0; f < F; f++)
            for (uint32_t v = 0; v < n * n; v++) {
                double theta = 3.14159 * (v / n + 0.5) / n, phi = 6.28318 * (v % n) / n;
                float *p = &A[((size_t)f * n * n + v) * 3];
                p[0] = (float)(std::sin(theta) * std::cos(phi) * (elongated ? 8 : 1));
                p[1] = (float)(std::sin(theta) * std::sin(phi));
                p[2] = (float)(std::cos(theta) + 0.01 * f * std::sin(phi));
            }
        std::vector<float> B = perturbed(A, 0.01f, rng);
        require_matches_reference(mesh, F, A, B);
    }
}

// ----------------------------------------------------------------------------------
// Properties
// ----------------------------------------------------------------------------------

TEST_CASE("identical animations give zero for every metric", "[metrics]")
{
    std::mt19937 rng(6);
    const uint32_t n = 6, F = 12;
    Mesh mesh = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, 0, F, rng);
    double kg = -1, worst = -1, diagonal = -1;
    REQUIRE(stm_metric_kg_error(n * n, F, A.data(), A.data(), &kg) == STM_OK);
    REQUIRE(stm_metric_max_error(n * n, F, A.data(), A.data(), &worst, &diagonal) == STM_OK);
    StedResult s = library_sted(mesh, F, A, A);
    REQUIRE(s.status == STM_OK);
    CHECK(kg == 0.0);
    CHECK(worst == 0.0);
    CHECK(diagonal > 0.0);
    CHECK(s.sted == 0.0);
    CHECK(s.spatial == 0.0);
    CHECK(s.temporal == 0.0);
}

TEST_CASE("KG error of a per-frame constant offset equals the closed form over frame "
          "centroids",
          "[metrics]")
{
    // Frame f: V points (h k, 0, 0) moved by t_f.  Centred on each frame's centroid,
    // ||A - E(A)||^2 = F h^2 V (V^2 - 1) / 12 whatever t_f (the per-vertex temporal mean
    // would not cancel t_f).  Decoded = original + c_f: ||A - A'||^2 = V sum |c_f|^2.
    // Every value is a small multiple of 2^-4, so all of it is exact in float.
    const uint32_t V = 9, F = 7;
    const double h = 0.5;
    std::vector<float> A((size_t)3 * V * F), B(A.size());
    double offsets2 = 0;
    for (uint32_t f = 0; f < F; f++) {
        const double t[3] = {0.25 * f, 2.0 * f, -0.5 * f};
        const double c[3] = {0.125 * f, -0.0625, 0.25 * (f % 3)};
        offsets2 += c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
        for (uint32_t k = 0; k < V; k++)
            for (int a = 0; a < 3; a++) {
                size_t i = ((size_t)f * V + k) * 3 + a;
                A[i] = (float)((a == 0 ? h * k : 0.0) + t[a]);
                B[i] = (float)(A[i] + c[a]);
            }
    }
    const double spread2 = F * h * h * V * (V * V - 1.0) / 12.0;
    const double expected = 100.0 * std::sqrt(V * offsets2 / spread2);
    double kg = -1;
    REQUIRE(stm_metric_kg_error(V, F, A.data(), B.data(), &kg) == STM_OK);
    CHECK(kg == Approx(expected).epsilon(1e-12));
}

TEST_CASE("KG error is invariant to translating both animations by one vector", "[metrics]")
{
    // Coordinates on a 2^-10 grid within [-4, 4] and an integer translation: the
    // translated floats are exact, so only the double accumulation can differ.
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> grid(-4096, 4096), noise(-16, 16);
    const uint32_t V = 40, F = 10;
    std::vector<float> A((size_t)3 * V * F), B(A.size());
    for (size_t i = 0; i < A.size(); i++) {
        A[i] = grid(rng) / 1024.0f;
        B[i] = A[i] + noise(rng) / 1024.0f;
    }
    std::vector<float> At(A), Bt(B);
    const float shift[3] = {3.0f, -5.0f, 7.0f};
    for (size_t i = 0; i < A.size(); i++) {
        At[i] += shift[i % 3];
        Bt[i] += shift[i % 3];
    }
    double kg = -1, kg_translated = -1;
    REQUIRE(stm_metric_kg_error(V, F, A.data(), B.data(), &kg) == STM_OK);
    REQUIRE(stm_metric_kg_error(V, F, At.data(), Bt.data(), &kg_translated) == STM_OK);
    REQUIRE(kg > 0);
    CHECK(kg_translated == Approx(kg).epsilon(1e-12));
}

TEST_CASE("max error is over all coordinates and the bounding box over all frames",
          "[metrics]")
{
    // Frame 0 spans the unit cube's corners (0,0,0) and (1,1,1); frame 1 is shifted by
    // (2, 0, 0): the whole animation spans [0,3] x [0,1] x [0,1].
    const uint32_t V = 2, F = 2;
    std::vector<float> A = {0, 0, 0, 1, 1, 1, 2, 0, 0, 3, 1, 1};
    std::vector<float> B(A);
    B[10] += 0.25f; // frame 1, vertex 1, y
    B[0] -= 0.125f;
    double worst = -1, diagonal = -1;
    REQUIRE(stm_metric_max_error(V, F, A.data(), B.data(), &worst, &diagonal) == STM_OK);
    CHECK(worst == 0.25);
    CHECK(diagonal == Approx(std::sqrt(11.0)).epsilon(1e-15));
    worst = -1;
    REQUIRE(stm_metric_max_error(V, F, A.data(), B.data(), &worst, nullptr) == STM_OK);
    CHECK(worst == 0.25);
    B[0] = -0.5f; // the very first coordinate
    REQUIRE(stm_metric_max_error(V, F, A.data(), B.data(), &worst, nullptr) == STM_OK);
    CHECK(worst == 0.5);
}

TEST_CASE("bpvf equals 8 bytes / (V F) and 0 when V or F is 0", "[metrics]")
{
    CHECK(stm_metric_bpvf(1000, 100, 10) == 8.0);
    CHECK(stm_metric_bpvf(12345, 7, 3) == Approx(8.0 * 12345 / 21).epsilon(1e-15));
    CHECK(stm_metric_bpvf(UINT64_C(1) << 40, 10000, 175) ==
          Approx(8.0 * 1099511627776.0 / 1750000.0).epsilon(1e-15));
    CHECK(stm_metric_bpvf(0, 10, 10) == 0.0);
    CHECK(stm_metric_bpvf(100, 0, 10) == 0.0);
    CHECK(stm_metric_bpvf(100, 10, 0) == 0.0);
}

TEST_CASE("STED spatial part ignores a uniform scaling of the decoded frames", "[metrics]")
{
    // Every edge then changes by the same relative amount: each weighted standard
    // deviation is 0 (up to rounding), while the temporal part is not.
    std::mt19937 rng(8);
    const uint32_t n = 6, F = 8;
    Mesh mesh = triangle_grid(n);
    // On a 2^-12 grid (|x| < 8) the coordinates times 33/32 stay exact in float.
    std::vector<float> A = wavy_sheet(n, 0, F, rng);
    for (float &c : A)
        c = std::round(c * 4096.0f) / 4096.0f;
    std::vector<float> B(A);
    for (float &c : B)
        c *= 1.03125f;
    StedResult s = library_sted(mesh, F, A, B);
    REQUIRE(s.status == STM_OK);
    CHECK(s.spatial < 1e-12);
    CHECK(s.temporal > 1e-3);
}

TEST_CASE("STED temporal part is 0 for a single frame", "[metrics]")
{
    std::mt19937 rng(9);
    const uint32_t n = 6;
    Mesh mesh = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, 0, 1, rng), B = perturbed(A, 0.01f, rng);
    StedResult s = library_sted(mesh, 1, A, B);
    reference::Sted ref = reference::sted(mesh, 1, A, B);
    REQUIRE(s.status == STM_OK);
    CHECK(s.temporal == 0.0);
    CHECK(s.sted == s.spatial);
    CHECK(s.spatial == Approx((double)ref.spatial).epsilon(1e-9));
}

TEST_CASE("STED normalises time by the point-set diameter of frame 0 and not the "
          "bounding-box diagonal",
          "[metrics]")
{
    // A regular tetrahedron: every pair is sqrt(8) apart, its box diagonal is sqrt(12).
    // No cells, so the spatial part is 0.  Between frames 0 and 1 vertex 0 moves by 0.1
    // in the original and by 0.2 in the decoded animation; the others stay still, so
    // their temporal edges are dt in both.  With F = 2 the window holds frame 1 only.
    const uint32_t V = 4, F = 2;
    std::vector<float> A = {1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1};
    A.insert(A.end(), A.begin(), A.end());
    std::vector<float> B(A);
    A[12] += 0.1f;
    B[12] += 0.2f;
    const double D2 = 8.0, dt = 0.0003;
    double m_orig = (double)A[12] - 1.0, m_dec = (double)B[12] - 1.0;
    double l = std::sqrt(m_orig * m_orig / D2 + dt * dt);
    double l_dec = std::sqrt(m_dec * m_dec / D2 + dt * dt);
    double expected_t = std::fabs(l_dec - l) / l / V;
    double sted = -1, spatial = -1, temporal = -1;
    REQUIRE(stm_metric_sted(V, F, A.data(), B.data(), 0, nullptr, nullptr, nullptr, nullptr,
                            &sted, &spatial, &temporal) == STM_OK);
    CHECK(spatial == 0.0);
    CHECK(temporal == Approx(expected_t).epsilon(1e-12));
    CHECK(sted == Approx(9.144e-05 * expected_t).epsilon(1e-12));
}

TEST_CASE("STED frees every allocation also when one fails", "[metrics]")
{
    std::mt19937 rng(10);
    const uint32_t n = 5, F = 4;
    Mesh mesh = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, 0, F, rng), B = perturbed(A, 0.01f, rng);
    StedResult expected = library_sted(mesh, F, A, B);
    REQUIRE(expected.status == STM_OK);

    CountingAllocator counter;
    stm_allocator hooks = {counting_alloc, counting_free, &counter};
    StedResult ok = library_sted(mesh, F, A, B, &hooks);
    REQUIRE(ok.status == STM_OK);
    CHECK(ok.sted == expected.sted);
    CHECK(counter.live == 0);
    const long allocations = counter.calls;
    REQUIRE(allocations > 0);

    for (long fail_at = 0; fail_at < allocations; fail_at++) {
        CountingAllocator failing;
        failing.fail_at = fail_at;
        stm_allocator failing_hooks = {counting_alloc, counting_free, &failing};
        StedResult r = library_sted(mesh, F, A, B, &failing_hooks);
        INFO("allocation " << fail_at << " of " << allocations << " fails");
        CHECK(r.status == STM_ERROR_OUT_OF_MEMORY);
        CHECK(r.sted == -1.0); // outputs untouched on failure
        CHECK(failing.live == 0);
    }
}

// ----------------------------------------------------------------------------------
// Invalid arguments
// ----------------------------------------------------------------------------------

TEST_CASE("metrics reject NULL pointers and zero sizes", "[metrics]")
{
    const uint32_t V = 3;
    std::vector<float> A = {0, 0, 0, 1, 0, 0, 0, 1, 0}, B(A);
    const uint32_t tri_offsets[] = {0, 3}, tri[] = {0, 1, 2};
    double out = -1, out2 = -1;
    const stm_status bad = STM_ERROR_INVALID_ARGUMENT;

    CHECK(stm_metric_kg_error(V, 1, nullptr, B.data(), &out) == bad);
    CHECK(stm_metric_kg_error(V, 1, A.data(), nullptr, &out) == bad);
    CHECK(stm_metric_kg_error(V, 1, A.data(), B.data(), nullptr) == bad);
    CHECK(stm_metric_kg_error(0, 1, A.data(), B.data(), &out) == bad);
    CHECK(stm_metric_kg_error(V, 0, A.data(), B.data(), &out) == bad);

    CHECK(stm_metric_max_error(V, 1, nullptr, B.data(), &out, &out2) == bad);
    CHECK(stm_metric_max_error(V, 1, A.data(), nullptr, &out, &out2) == bad);
    CHECK(stm_metric_max_error(V, 1, A.data(), B.data(), nullptr, &out2) == bad);
    CHECK(stm_metric_max_error(0, 1, A.data(), B.data(), &out, &out2) == bad);
    CHECK(stm_metric_max_error(V, 0, A.data(), B.data(), &out, &out2) == bad);

    CHECK(stm_metric_sted(V, 1, nullptr, B.data(), 1, nullptr, tri_offsets, tri, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 1, A.data(), nullptr, 1, nullptr, tri_offsets, tri, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 1, A.data(), B.data(), 1, nullptr, tri_offsets, tri, nullptr,
                          nullptr, &out, &out2) == bad);
    CHECK(stm_metric_sted(0, 1, A.data(), B.data(), 1, nullptr, tri_offsets, tri, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 0, A.data(), B.data(), 1, nullptr, tri_offsets, tri, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 1, A.data(), B.data(), 1, nullptr, nullptr, tri, nullptr, &out,
                          nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 1, A.data(), B.data(), 1, nullptr, tri_offsets, nullptr,
                          nullptr, &out, nullptr, nullptr) == bad);
    CHECK(out == -1);
    CHECK(out2 == -1);
}

TEST_CASE("STED rejects out-of-range cell ids and malformed cells", "[metrics]")
{
    const uint32_t V = 3;
    std::vector<float> A = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 1, 1}, B(A);
    const uint32_t offsets[] = {0, 3}, out_of_range[] = {0, 1, 3}, ok[] = {0, 1, 2};
    const uint32_t bad_start[] = {1, 3}, decreasing[] = {0, 3, 2};
    const uint8_t unknown_type[] = {42}, tetra_type[] = {STM_CELL_TETRA};
    double out = -1;
    const stm_status bad = STM_ERROR_INVALID_ARGUMENT;
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 1, nullptr, offsets, out_of_range,
                          nullptr, &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 1, nullptr, bad_start, ok, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 2, nullptr, decreasing, ok, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 1, unknown_type, offsets, ok, nullptr,
                          &out, nullptr, nullptr) == bad);
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 1, tetra_type, offsets, ok, nullptr,
                          &out, nullptr, nullptr) == bad); // a tetra needs 4 points
    CHECK(out == -1);
    CHECK(stm_metric_sted(V, 2, A.data(), B.data(), 1, nullptr, offsets, ok, nullptr, &out,
                          nullptr, nullptr) == STM_OK);
}

TEST_CASE("metrics reject non-finite coordinates", "[metrics]")
{
    const uint32_t V = 3;
    const uint32_t offsets[] = {0, 3}, tri[] = {0, 1, 2};
    const float specials[] = {std::numeric_limits<float>::quiet_NaN(),
                              std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity()};
    for (float special : specials) {
        std::vector<float> A = {0, 0, 0, 1, 0, 0, 0, 1, 0}, B(A);
        for (int which = 0; which < 2; which++) {
            std::vector<float> a(A), b(B);
            (which ? b : a)[4] = special;
            double out = -1, out2 = -1;
            CHECK(stm_metric_kg_error(V, 1, a.data(), b.data(), &out) ==
                  STM_ERROR_INVALID_ARGUMENT);
            CHECK(stm_metric_max_error(V, 1, a.data(), b.data(), &out, &out2) ==
                  STM_ERROR_INVALID_ARGUMENT);
            CHECK(stm_metric_sted(V, 1, a.data(), b.data(), 1, nullptr, offsets, tri,
                                  nullptr, &out, nullptr, nullptr) ==
                  STM_ERROR_INVALID_ARGUMENT);
        }
    }
}

TEST_CASE("metrics reject frame counts whose array size overflows", "[metrics]")
{
    // The arrays are never read: the size check comes first.
    std::vector<float> A(30), B(30);
    const uint64_t huge = UINT64_MAX / 2;
    double out = -1, out2 = -1;
    CHECK(stm_metric_kg_error(10, huge, A.data(), B.data(), &out) ==
          STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_metric_max_error(10, huge, A.data(), B.data(), &out, &out2) ==
          STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_metric_sted(10, huge, A.data(), B.data(), 0, nullptr, nullptr, nullptr, nullptr,
                          &out, nullptr, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_metric_kg_error(UINT32_MAX, UINT64_MAX / UINT32_MAX, A.data(), B.data(),
                              &out) == STM_ERROR_INVALID_ARGUMENT);
}

TEST_CASE("metrics reject animations without spatial extent", "[metrics]")
{
    // KG's denominator is 0 when every frame is a single point; STED's temporal scale
    // D is 0 when frame 0 is.  STED of one such frame needs no D.
    const uint32_t V = 3, F = 2;
    std::vector<float> A(3 * V * F, 0.5f), B(A);
    B[0] = 1.0f;
    double out = -1;
    CHECK(stm_metric_kg_error(V, F, A.data(), B.data(), &out) == STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_metric_sted(V, F, A.data(), B.data(), 0, nullptr, nullptr, nullptr, nullptr,
                          &out, nullptr, nullptr) == STM_ERROR_INVALID_ARGUMENT);
    CHECK(stm_metric_sted(V, 1, A.data(), B.data(), 0, nullptr, nullptr, nullptr, nullptr,
                          &out, nullptr, nullptr) == STM_OK);
    CHECK(out == 0.0);
}
