// Tests of the vertex-normal error (stm_metric_normal_error; docs/metrics.md,
// "Vertex-normal error").
//
// Most cases are built so that the answer is known in closed form: a hinge of two
// triangles of unequal area folded by a known angle, rigid rotations, triangles
// turned by known angles for the percentile.  A brute-force reference (normals per
// triangle in long double, every angle kept and sorted) checks a random mesh of
// triangles and quads.
#include <catch2/catch.hpp>

#include "stm.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

namespace {

const double kPi = 3.14159265358979323846;

// Cells in the layout of stm_encoder_set_mesh; empty `types` stands for NULL.
struct Cells {
    uint32_t num_vertices = 0;
    std::vector<uint8_t> types;
    std::vector<uint32_t> offsets{0};
    std::vector<uint32_t> points;

    size_t count() const { return offsets.size() - 1; }
    const uint8_t *types_or_null() const { return types.empty() ? nullptr : types.data(); }
    void add(std::vector<uint32_t> cell, uint8_t type = 0)
    {
        points.insert(points.end(), cell.begin(), cell.end());
        offsets.push_back((uint32_t)points.size());
        if (type)
            types.push_back(type);
    }
};

struct Result {
    stm_status status;
    stm_normal_error e;
};

Result normal_error(const Cells &c, uint64_t F, const std::vector<float> &A,
                    const std::vector<float> &B, const stm_allocator *alloc = nullptr)
{
    Result r;
    r.e.mean_deg = r.e.p95_deg = r.e.max_deg = -1.0;
    r.e.counted = r.e.degenerate = 12345;
    r.e.faceless = 12345;
    r.status = stm_metric_normal_error(c.num_vertices, F, A.data(), B.data(), c.count(),
                                       c.types_or_null(), c.offsets.data(), c.points.data(),
                                       alloc, &r.e);
    return r;
}

// n x n vertices on a wavy sheet, two triangles per square (types NULL), F frames that
// move the wave.
Cells triangle_grid(uint32_t n)
{
    Cells c;
    c.num_vertices = n * n;
    for (uint32_t i = 0; i + 1 < n; i++)
        for (uint32_t j = 0; j + 1 < n; j++) {
            uint32_t a = i * n + j, b = a + 1, d = a + n, e = d + 1;
            c.add({a, b, e});
            c.add({a, e, d});
        }
    return c;
}

std::vector<float> wavy_sheet(uint32_t n, uint64_t F)
{
    std::vector<float> xyz;
    for (uint64_t f = 0; f < F; f++)
        for (uint32_t i = 0; i < n; i++)
            for (uint32_t j = 0; j < n; j++) {
                double x = j, y = i;
                xyz.push_back((float)x);
                xyz.push_back((float)y);
                xyz.push_back((float)(0.6 * std::sin(0.7 * x + 0.3 * f) *
                                      std::cos(0.5 * y - 0.2 * f)));
            }
    return xyz;
}

// Every point rotated by `deg` about the unit axis (ax, ay, az) through `centre`.
std::vector<float> rotated(const std::vector<float> &xyz, double deg, double ax, double ay,
                           double az, const double centre[3])
{
    double t = deg * kPi / 180.0, c = std::cos(t), s = std::sin(t), k = 1 - c;
    double R[3][3] = {{c + ax * ax * k, ax * ay * k - az * s, ax * az * k + ay * s},
                      {ay * ax * k + az * s, c + ay * ay * k, ay * az * k - ax * s},
                      {az * ax * k - ay * s, az * ay * k + ax * s, c + az * az * k}};
    std::vector<float> out(xyz.size());
    for (size_t i = 0; i < xyz.size(); i += 3) {
        double p[3] = {xyz[i] - centre[0], xyz[i + 1] - centre[1], xyz[i + 2] - centre[2]};
        for (int r = 0; r < 3; r++)
            out[i + r] = (float)(centre[r] + R[r][0] * p[0] + R[r][1] * p[1] + R[r][2] * p[2]);
    }
    return out;
}

std::vector<float> perturbed(const std::vector<float> &xyz, float amplitude, std::mt19937 &rng)
{
    std::uniform_real_distribution<float> u(-amplitude, amplitude);
    std::vector<float> out(xyz);
    for (float &x : out)
        x += u(rng);
    return out;
}

// The brute-force reference: every face fanned from its first point, each triangle's
// normal added to its vertices in long double, every angle kept; mean, nearest-rank
// 95th percentile (sorted) and max.
struct Reference {
    double mean = 0, p95 = 0, max = 0;
    uint64_t counted = 0, degenerate = 0;
};

Reference reference(const Cells &c, uint64_t F, const std::vector<float> &A,
                    const std::vector<float> &B)
{
    const uint32_t V = c.num_vertices;
    std::vector<double> angles;
    Reference ref;
    for (uint64_t f = 0; f < F; f++) {
        std::vector<long double> na(3 * (size_t)V, 0), nb(3 * (size_t)V, 0);
        std::vector<bool> on(V, false);
        for (size_t k = 0; k < c.count(); k++) {
            const uint32_t *p = c.points.data() + c.offsets[k];
            uint32_t n = c.offsets[k + 1] - c.offsets[k];
            for (uint32_t i = 1; i + 1 < n; i++) {
                uint32_t t[3] = {p[0], p[i], p[i + 1]};
                for (int which = 0; which < 2; which++) {
                    const float *x = (which ? B : A).data() + f * 3 * (size_t)V;
                    std::vector<long double> &sum = which ? nb : na;
                    long double u[3], w[3];
                    for (int d = 0; d < 3; d++) {
                        u[d] = (long double)x[3 * t[1] + d] - x[3 * t[0] + d];
                        w[d] = (long double)x[3 * t[2] + d] - x[3 * t[0] + d];
                    }
                    long double cr[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                                         u[0] * w[1] - u[1] * w[0]};
                    for (int q = 0; q < 3; q++)
                        for (int d = 0; d < 3; d++)
                            sum[3 * t[q] + d] += cr[d];
                }
            }
            for (uint32_t i = 0; i < n; i++)
                on[p[i]] = true;
        }
        for (uint32_t v = 0; v < V; v++) {
            if (!on[v])
                continue;
            long double la = 0, lb = 0, dot = 0;
            for (int d = 0; d < 3; d++) {
                la += na[3 * v + d] * na[3 * v + d];
                lb += nb[3 * v + d] * nb[3 * v + d];
                dot += na[3 * v + d] * nb[3 * v + d];
            }
            if (la == 0 || lb == 0) {
                ref.degenerate++;
                continue;
            }
            long double cosine = dot / std::sqrt(la * lb);
            cosine = std::max((long double)-1, std::min((long double)1, cosine));
            angles.push_back((double)(std::acos(cosine) * 180 / (long double)kPi));
        }
    }
    ref.counted = angles.size();
    if (angles.empty())
        return ref;
    std::sort(angles.begin(), angles.end());
    long double sum = 0;
    for (double a : angles)
        sum += a;
    ref.mean = (double)(sum / angles.size());
    ref.p95 = angles[(size_t)std::ceil(0.95 * (double)angles.size()) - 1];
    ref.max = angles.back();
    return ref;
}

struct CountingAllocator {
    long calls = 0, fail_at = -1;
    size_t live = 0;
};

void *counting_alloc(void *opaque, size_t size)
{
    auto *c = static_cast<CountingAllocator *>(opaque);
    if (c->calls++ == c->fail_at)
        return nullptr;
    auto *p = static_cast<size_t *>(std::malloc(size + sizeof(size_t) * 2));
    if (!p)
        return nullptr;
    p[0] = size;
    c->live += size;
    return p + 2;
}

void counting_free(void *opaque, void *ptr)
{
    auto *c = static_cast<CountingAllocator *>(opaque);
    if (!ptr)
        return;
    size_t *p = static_cast<size_t *>(ptr) - 2;
    c->live -= p[0];
    std::free(p);
}

// A hinge: triangles A = (1, 0, 2) and B = (0, 3, 2) share the edge 0-2 on the y axis,
// both in the z = 0 plane with normals +z; B has twice A's area.
Cells hinge_cells()
{
    Cells c;
    c.num_vertices = 4;
    c.add({1, 0, 2});
    c.add({0, 3, 2});
    return c;
}

std::vector<float> hinge_flat()
{
    return {0, 0, 0, -1, 0.5f, 0, 0, 1, 0, 2, 0.5f, 0};
}

// The hinge with vertex 1 turned by `deg` about the y axis (the shared edge): triangle
// A turns rigidly, so its normal turns by exactly that angle.
std::vector<float> hinge_folded(double deg)
{
    double t = deg * kPi / 180.0;
    std::vector<float> xyz = hinge_flat();
    xyz[3] = (float)-std::cos(t);
    xyz[5] = (float)std::sin(t);
    return xyz;
}

} // namespace

TEST_CASE("normal error of identical animations is 0 on every vertex", "[metrics][normals]")
{
    const uint32_t n = 6, F = 5;
    Cells c = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, F);
    Result r = normal_error(c, F, A, A);
    REQUIRE(r.status == STM_OK);
    CHECK(r.e.mean_deg == 0.0);
    CHECK(r.e.p95_deg == 0.0);
    CHECK(r.e.max_deg == 0.0);
    CHECK(r.e.counted == (uint64_t)n * n * F);
    CHECK(r.e.degenerate == 0);
    CHECK(r.e.faceless == 0);
}

TEST_CASE("normal error of a folded hinge is the fold at the tip and the area-weighted "
          "bisector's turn on the shared edge", "[metrics][normals]")
{
    Cells c = hinge_cells();
    std::vector<float> A = hinge_flat();

    // 90 degrees: every coordinate exact.  Vertex 1 (only in A) turns by 90, vertex 3
    // (only in B) by 0, vertices 0 and 2 from (0, 0, 3) to (1, 0, 2): atan(1/2).  An
    // unweighted sum of unit normals would give 45 there.
    Result r = normal_error(c, 1, A, hinge_folded(90));
    REQUIRE(r.status == STM_OK);
    const double edge = std::atan2(1.0, 2.0) * 180 / kPi;
    CHECK(r.e.counted == 4);
    CHECK(r.e.max_deg == Approx(90.0).margin(1e-9));
    CHECK(r.e.mean_deg == Approx((90.0 + 2 * edge) / 4).margin(1e-9));
    CHECK(r.e.p95_deg == Approx(90.0).margin(1e-9)); // nearest rank: the 4th of 4

    // 60 degrees: atan2(sin 60, 2 + cos 60) on the edge.
    r = normal_error(c, 1, A, hinge_folded(60));
    REQUIRE(r.status == STM_OK);
    const double t = 60 * kPi / 180;
    const double edge60 = std::atan2(std::sin(t), 2 + std::cos(t)) * 180 / kPi;
    CHECK(r.e.max_deg == Approx(60.0).margin(1e-5));
    CHECK(r.e.mean_deg == Approx((60.0 + 2 * edge60) / 4).margin(1e-5));

    // Folded flat onto B (180 degrees): A's normal reverses; on the edge the sum goes
    // from (0, 0, 3) to (0, 0, 1), which has not turned at all.
    r = normal_error(c, 1, A, hinge_folded(180));
    REQUIRE(r.status == STM_OK);
    CHECK(r.e.max_deg == Approx(180.0).margin(1e-5));
    CHECK(r.e.mean_deg == Approx(45.0).margin(1e-5));
    CHECK(r.e.degenerate == 0);
}

TEST_CASE("a rigid rotation of the decoded mesh by theta gives theta on every vertex",
          "[metrics][normals]")
{
    // A rotation by theta turns a normal by theta exactly when the normal is
    // perpendicular to the axis.  A sheet waving along x only (z = f(x)) has every
    // normal in the xz plane: turned about the y axis, every vertex is theta off.
    const uint32_t n = 7, F = 3;
    Cells c = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, F);
    for (size_t i = 0; i < A.size(); i += 3)
        A[i + 2] = (float)(0.6 * std::sin(0.7 * A[i] + 0.3 * (double)(i / (3 * n * n))));
    const double centre[3] = {3, 3, 0};
    for (double deg : {5.0, 30.0, 90.0, 150.0}) {
        Result r = normal_error(c, F, A, rotated(A, deg, 0, 1, 0, centre));
        INFO("rotation by " << deg << " degrees about the y axis");
        REQUIRE(r.status == STM_OK);
        CHECK(r.e.counted == (uint64_t)n * n * F);
        // Float rounding of the rotated coordinates moves each normal by ~1e-5 degree.
        CHECK(r.e.mean_deg == Approx(deg).margin(1e-4));
        CHECK(r.e.p95_deg == Approx(deg).margin(1e-4));
        CHECK(r.e.max_deg == Approx(deg).margin(1e-4));
    }
}

TEST_CASE("a rigid rotation about any axis turns each normal by the closed-form angle",
          "[metrics][normals]")
{
    // Turning by theta about unit axis a moves unit normal u by phi with
    // cos phi = cos theta + (1 - cos theta) (u . a)^2; the normals u of the original
    // come from the brute-force reference's sums.
    const uint32_t n = 7, F = 2;
    Cells c = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, F);
    const double centre[3] = {3, 3, 0}, deg = 70, ax = 0, ay = 0.6, az = 0.8;
    const double t = deg * kPi / 180;
    std::vector<double> phi;
    for (uint64_t f = 0; f < F; f++) {
        std::vector<long double> sum(3 * (size_t)c.num_vertices, 0);
        const float *x = A.data() + f * 3 * (size_t)c.num_vertices;
        for (size_t k = 0; k < c.count(); k++) {
            const uint32_t *p = c.points.data() + c.offsets[k];
            long double u[3], w[3];
            for (int d = 0; d < 3; d++) {
                u[d] = (long double)x[3 * p[1] + d] - x[3 * p[0] + d];
                w[d] = (long double)x[3 * p[2] + d] - x[3 * p[0] + d];
            }
            long double cr[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                                 u[0] * w[1] - u[1] * w[0]};
            for (int q = 0; q < 3; q++)
                for (int d = 0; d < 3; d++)
                    sum[3 * p[q] + d] += cr[d];
        }
        for (uint32_t v = 0; v < c.num_vertices; v++) {
            long double *s = &sum[3 * (size_t)v];
            long double len = std::sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
            double dot = (double)((s[0] * ax + s[1] * ay + s[2] * az) / len);
            double cosine = std::cos(t) + (1 - std::cos(t)) * dot * dot;
            phi.push_back(std::acos(std::min(1.0, cosine)) * 180 / kPi);
        }
    }
    std::sort(phi.begin(), phi.end());
    double mean = 0;
    for (double p : phi)
        mean += p / (double)phi.size();
    const double p95 = phi[(size_t)std::ceil(0.95 * (double)phi.size()) - 1];
    REQUIRE(phi.back() - phi.front() > 5); // the angles do differ across the sheet

    Result r = normal_error(c, F, A, rotated(A, deg, ax, ay, az, centre));
    REQUIRE(r.status == STM_OK);
    CHECK(r.e.counted == phi.size());
    CHECK(r.e.mean_deg == Approx(mean).margin(1e-4));
    CHECK(r.e.max_deg == Approx(phi.back()).margin(1e-4));
    CHECK(r.e.p95_deg > p95 - 1e-4);
    CHECK(r.e.p95_deg < p95 + 1e-3 + 1e-4);
}

TEST_CASE("normal error is invariant under a common translation and scaling",
          "[metrics][normals]")
{
    std::mt19937 rng(3);
    const uint32_t n = 6, F = 4;
    Cells c = triangle_grid(n);
    std::vector<float> A = wavy_sheet(n, F), B = perturbed(A, 0.05f, rng);
    Result base = normal_error(c, F, A, B);
    REQUIRE(base.status == STM_OK);
    REQUIRE(base.e.mean_deg > 0.1); // the perturbation is visible

    SECTION("a power of two scales every difference exactly: the same bits")
    {
        std::vector<float> As(A), Bs(B);
        for (float &x : As)
            x *= 0.125f;
        for (float &x : Bs)
            x *= 0.125f;
        Result r = normal_error(c, F, As, Bs);
        REQUIRE(r.status == STM_OK);
        CHECK(r.e.mean_deg == base.e.mean_deg);
        CHECK(r.e.p95_deg == base.e.p95_deg);
        CHECK(r.e.max_deg == base.e.max_deg);
    }
    SECTION("other scales and translations: equal to float rounding")
    {
        const double scales[] = {1e-3, 37.5, 1e4};
        const float shift[3] = {123.25f, -40.5f, 7.75f};
        for (double s : scales) {
            std::vector<float> At(A), Bt(B);
            for (size_t i = 0; i < A.size(); i++) {
                At[i] = (float)(s * A[i] + shift[i % 3] * s);
                Bt[i] = (float)(s * B[i] + shift[i % 3] * s);
            }
            Result r = normal_error(c, F, At, Bt);
            INFO("scale " << s);
            REQUIRE(r.status == STM_OK);
            CHECK(r.e.counted == base.e.counted);
            CHECK(r.e.mean_deg == Approx(base.e.mean_deg).epsilon(1e-4));
            CHECK(r.e.max_deg == Approx(base.e.max_deg).epsilon(1e-4));
            CHECK(r.e.p95_deg == Approx(base.e.p95_deg).margin(2e-3));
        }
    }
}

TEST_CASE("normal error matches a brute-force reference on a mesh of triangles and quads",
          "[metrics][normals]")
{
    std::mt19937 rng(17);
    const uint32_t n = 9, F = 6;
    Cells c;
    c.num_vertices = n * n;
    for (uint32_t i = 0; i + 1 < n; i++)
        for (uint32_t j = 0; j + 1 < n; j++) {
            uint32_t a = i * n + j, b = a + 1, d = a + n, e = d + 1;
            if ((i + j) % 3 == 0) {
                c.add({a, b, e, d}, STM_CELL_QUAD);
            } else {
                c.add({a, b, e}, STM_CELL_TRIANGLE);
                c.add({a, e, d}, STM_CELL_TRIANGLE);
            }
        }
    std::vector<float> A = wavy_sheet(n, F), B = perturbed(A, 0.08f, rng);
    Result r = normal_error(c, F, A, B);
    Reference ref = reference(c, F, A, B);
    REQUIRE(r.status == STM_OK);
    REQUIRE(ref.counted == (uint64_t)n * n * F);
    CHECK(r.e.counted == ref.counted);
    CHECK(r.e.degenerate == 0);
    CHECK(r.e.mean_deg == Approx(ref.mean).epsilon(1e-9));
    CHECK(r.e.max_deg == Approx(ref.max).epsilon(1e-9));
    // The histogram's documented resolution: a measured angle in [exact, exact + 0.001).
    CHECK(r.e.p95_deg >= ref.p95 - 1e-9);
    CHECK(r.e.p95_deg < ref.p95 + 1e-3);
}

TEST_CASE("the 95th percentile is the nearest rank, to 0.001 degree", "[metrics][normals]")
{
    // 20 separate triangles in the z = 0 plane; the decoded one k turns by k degrees
    // about an axis in its plane, so its 3 vertices are k degrees off: 60 angles, 3 of
    // each of 1..20.  Nearest rank: the ceil(0.95 * 60) = 57th smallest, 19.
    Cells c;
    std::vector<float> A, B;
    auto add_turned = [&](double deg) {
        uint32_t base = c.num_vertices;
        float x0 = (float)(3 * base);
        std::vector<float> tri = {x0, 0, 0, x0 + 1, 0, 0, x0, 1, 0};
        const double centre[3] = {x0, 0, 0};
        std::vector<float> turned = rotated(tri, deg, 1, 0, 0, centre);
        A.insert(A.end(), tri.begin(), tri.end());
        B.insert(B.end(), turned.begin(), turned.end());
        c.add({base, base + 1, base + 2});
        c.num_vertices += 3;
    };
    for (int k = 1; k <= 20; k++)
        add_turned(k);
    Result r = normal_error(c, 1, A, B);
    REQUIRE(r.status == STM_OK);
    CHECK(r.e.counted == 60);
    CHECK(r.e.mean_deg == Approx(10.5).margin(1e-5));
    CHECK(r.e.max_deg == Approx(20.0).margin(1e-5));
    CHECK(r.e.p95_deg == Approx(19.0).margin(1e-5)); // not 19.05 (interpolated)

    // Two angles 0.0005 degree apart in one 0.001-degree bin at the rank: the figure
    // is the larger, a measured angle, less than 0.001 above the exact one.
    c = Cells();
    A.clear();
    B.clear();
    for (int k = 0; k < 18; k++)
        add_turned(1.0);
    add_turned(10.0002);
    add_turned(10.0007);
    r = normal_error(c, 1, A, B);
    REQUIRE(r.status == STM_OK);
    CHECK(r.e.counted == 60);
    CHECK(r.e.p95_deg >= 10.0002 - 1e-5); // the 57th smallest is 10.0002
    CHECK(r.e.p95_deg < 10.0002 + 1e-3);
    CHECK(r.e.max_deg == Approx(10.0007).margin(1e-5));
}

TEST_CASE("polygons count as the fan of their first point", "[metrics][normals]")
{
    // A non-planar quad whose decoded copy bends further: a quad, a polygon of 4 points
    // and the two fan triangles from point 0 give the same bits; the other diagonal does
    // not.
    std::vector<float> A = {0, 0, 0, 1, 0, 0.1f, 1, 1, 0, 0, 1, 0.2f};
    std::vector<float> B = {0, 0, 0, 1, 0, 0.4f, 1, 1, -0.1f, 0, 1, 0.3f};
    Cells quad, polygon, untyped, fan, other;
    quad.num_vertices = polygon.num_vertices = untyped.num_vertices = fan.num_vertices =
        other.num_vertices = 4;
    quad.add({0, 1, 2, 3}, STM_CELL_QUAD);
    polygon.add({0, 1, 2, 3}, STM_CELL_POLYGON);
    untyped.add({0, 1, 2, 3});
    fan.add({0, 1, 2}, STM_CELL_TRIANGLE);
    fan.add({0, 2, 3}, STM_CELL_TRIANGLE);
    other.add({1, 2, 3}, STM_CELL_TRIANGLE);
    other.add({1, 3, 0}, STM_CELL_TRIANGLE);
    Result q = normal_error(quad, 1, A, B), p = normal_error(polygon, 1, A, B),
           u = normal_error(untyped, 1, A, B), t = normal_error(fan, 1, A, B),
           o = normal_error(other, 1, A, B);
    REQUIRE(q.status == STM_OK);
    REQUIRE(o.status == STM_OK);
    for (const Result *r : {&p, &u, &t}) {
        REQUIRE(r->status == STM_OK);
        CHECK(r->e.mean_deg == q.e.mean_deg);
        CHECK(r->e.p95_deg == q.e.p95_deg);
        CHECK(r->e.max_deg == q.e.max_deg);
    }
    CHECK(std::fabs(o.e.mean_deg - q.e.mean_deg) > 0.1);

    // A pentagon is the fan (0 1 2), (0 2 3), (0 3 4).
    std::mt19937 rng(5);
    std::vector<float> A5 = {0, 0, 0, 2, 0, 0.3f, 3, 2, 0, 1, 3, 0.2f, -1, 2, -0.1f};
    std::vector<float> B5 = perturbed(A5, 0.2f, rng);
    Cells penta, fan5;
    penta.num_vertices = fan5.num_vertices = 5;
    penta.add({0, 1, 2, 3, 4}, STM_CELL_POLYGON);
    fan5.add({0, 1, 2}, STM_CELL_TRIANGLE);
    fan5.add({0, 2, 3}, STM_CELL_TRIANGLE);
    fan5.add({0, 3, 4}, STM_CELL_TRIANGLE);
    Result pr = normal_error(penta, 1, A5, B5), fr = normal_error(fan5, 1, A5, B5);
    REQUIRE(pr.status == STM_OK);
    REQUIRE(fr.status == STM_OK);
    CHECK(pr.e.mean_deg > 0.1);
    CHECK(pr.e.mean_deg == fr.e.mean_deg);
    CHECK(pr.e.max_deg == fr.e.max_deg);
}

TEST_CASE("3D cells contribute their boundary faces, outward in VTK order",
          "[metrics][normals]")
{
    std::mt19937 rng(11);
    // Each solid on its VTK reference points, and its surface written out by hand with
    // every face counterclockwise seen from outside (docs/metrics.md lists the same
    // faces, starting at the same point).
    struct Solid {
        uint8_t type;
        std::vector<float> xyz;
        std::vector<std::vector<uint32_t>> faces;
    } solids[] = {
        {STM_CELL_TETRA,
         {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1},
         {{0, 1, 3}, {1, 2, 3}, {2, 0, 3}, {0, 2, 1}}},
        {STM_CELL_HEXAHEDRON,
         {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 1, 1, 1, 0, 1, 1},
         {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4}, {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}}},
        {STM_CELL_WEDGE, // VTK: (0, 1, 2)'s normal points away from (3, 4, 5)
         {0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 0, 1, 0, 1, 1, 1, 0, 1},
         {{0, 1, 2}, {3, 5, 4}, {0, 3, 4, 1}, {1, 4, 5, 2}, {0, 2, 5, 3}}},
        {STM_CELL_PYRAMID,
         {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0.5f, 1},
         {{0, 3, 2, 1}, {0, 1, 4}, {1, 2, 4}, {2, 3, 4}, {3, 0, 4}}},
    };
    for (const Solid &s : solids) {
        INFO("VTK cell type " << (int)s.type);
        const uint32_t V = (uint32_t)(s.xyz.size() / 3);
        Cells solid, surface, inverted;
        solid.num_vertices = surface.num_vertices = inverted.num_vertices = V;
        std::vector<uint32_t> all(V);
        for (uint32_t i = 0; i < V; i++)
            all[i] = i;
        solid.add(all, s.type);
        for (size_t k = 0; k < s.faces.size(); k++) {
            surface.add(s.faces[k], STM_CELL_POLYGON);
            std::vector<uint32_t> f = s.faces[k];
            if (k == 0)
                std::reverse(f.begin() + 1, f.end()); // one face turned inward
            inverted.add(f, STM_CELL_POLYGON);
        }
        std::vector<float> B = perturbed(s.xyz, 0.15f, rng);
        Result a = normal_error(solid, 1, s.xyz, B), b = normal_error(surface, 1, s.xyz, B),
               w = normal_error(inverted, 1, s.xyz, B);
        REQUIRE(a.status == STM_OK);
        REQUIRE(b.status == STM_OK);
        REQUIRE(w.status == STM_OK);
        CHECK(a.e.counted == V);
        CHECK(a.e.faceless == 0);
        CHECK(a.e.mean_deg > 0.1);
        // The same sums in another order (the boundary faces are sorted): equal to
        // the last bits.
        CHECK(a.e.mean_deg == Approx(b.e.mean_deg).epsilon(1e-12));
        CHECK(a.e.p95_deg == Approx(b.e.p95_deg).epsilon(1e-12));
        CHECK(a.e.max_deg == Approx(b.e.max_deg).epsilon(1e-12));
        // The comparison sees orientation: one face inward changes the figures.
        CHECK(std::fabs(w.e.mean_deg - b.e.mean_deg) > 1e-3);
    }
}

TEST_CASE("faces shared by two 3D cells are inside and left out", "[metrics][normals]")
{
    // 3 x 3 x 3 points, 2 x 2 x 2 hexahedra: the centre point (13) is on no boundary
    // face; the result equals that of the 24 outer quads, as VTK orders them.
    std::mt19937 rng(23);
    auto id = [](uint32_t x, uint32_t y, uint32_t z) { return x + 3 * y + 9 * z; };
    Cells block, outer;
    block.num_vertices = outer.num_vertices = 27;
    std::vector<float> A;
    for (uint32_t z = 0; z < 3; z++)
        for (uint32_t y = 0; y < 3; y++)
            for (uint32_t x = 0; x < 3; x++) {
                A.push_back((float)x);
                A.push_back((float)y);
                A.push_back((float)z);
            }
    for (uint32_t z = 0; z < 2; z++)
        for (uint32_t y = 0; y < 2; y++)
            for (uint32_t x = 0; x < 2; x++) {
                uint32_t p[8] = {id(x, y, z),         id(x + 1, y, z),
                                 id(x + 1, y + 1, z), id(x, y + 1, z),
                                 id(x, y, z + 1),     id(x + 1, y, z + 1),
                                 id(x + 1, y + 1, z + 1), id(x, y + 1, z + 1)};
                block.add(std::vector<uint32_t>(p, p + 8), STM_CELL_HEXAHEDRON);
                // The hexahedron's faces (VTK order) that lie on the block's outside.
                const uint32_t faces[6][4] = {{0, 4, 7, 3}, {1, 2, 6, 5}, {0, 1, 5, 4},
                                              {3, 7, 6, 2}, {0, 3, 2, 1}, {4, 5, 6, 7}};
                const bool outside[6] = {x == 0, x == 1, y == 0, y == 1, z == 0, z == 1};
                for (int f = 0; f < 6; f++)
                    if (outside[f])
                        outer.add({p[faces[f][0]], p[faces[f][1]], p[faces[f][2]],
                                   p[faces[f][3]]},
                                  STM_CELL_QUAD);
            }
    REQUIRE(outer.count() == 24);
    std::vector<float> B = perturbed(A, 0.1f, rng);
    Result a = normal_error(block, 1, A, B), b = normal_error(outer, 1, A, B);
    REQUIRE(a.status == STM_OK);
    REQUIRE(b.status == STM_OK);
    CHECK(a.e.faceless == 1);
    CHECK(b.e.faceless == 1);
    CHECK(a.e.counted == 26);
    CHECK(a.e.mean_deg > 0.1);
    CHECK(a.e.mean_deg == Approx(b.e.mean_deg).epsilon(1e-12));
    CHECK(a.e.p95_deg == Approx(b.e.p95_deg).epsilon(1e-12));
    CHECK(a.e.max_deg == Approx(b.e.max_deg).epsilon(1e-12));
}

TEST_CASE("normal error leaves out faceless vertices and zero normals, and counts them",
          "[metrics][normals]")
{
    SECTION("vertices in lines, vertex cells or no cell have no normal")
    {
        // Hinge (4 vertices), then a line 4-5, a vertex cell 6 and an unused vertex 7.
        Cells c = hinge_cells();
        c.num_vertices = 8;
        c.types = {STM_CELL_TRIANGLE, STM_CELL_TRIANGLE};
        c.add({4, 5}, STM_CELL_LINE);
        c.add({6}, STM_CELL_VERTEX);
        std::vector<float> A = hinge_flat(), B = hinge_folded(90);
        std::vector<float> tail = {5, 0, 0, 6, 0, 0, 7, 0, 0, 8, 0, 0};
        A.insert(A.end(), tail.begin(), tail.end());
        tail[0] = 9; // moved: no normal, no effect
        B.insert(B.end(), tail.begin(), tail.end());
        Result r = normal_error(c, 1, A, B);
        REQUIRE(r.status == STM_OK);
        CHECK(r.e.faceless == 4);
        CHECK(r.e.counted == 4);
        CHECK(r.e.degenerate == 0);
        CHECK(r.e.max_deg == Approx(90.0).margin(1e-9));
    }
    SECTION("no face at all: STM_OK, NaN angles, nothing counted")
    {
        Cells c;
        c.num_vertices = 3;
        c.add({0, 1, 2}, STM_CELL_POLY_LINE);
        std::vector<float> A = {0, 0, 0, 1, 0, 0, 2, 1, 0};
        Result r = normal_error(c, 1, A, A);
        REQUIRE(r.status == STM_OK);
        CHECK(std::isnan(r.e.mean_deg));
        CHECK(std::isnan(r.e.p95_deg));
        CHECK(std::isnan(r.e.max_deg));
        CHECK(r.e.counted == 0);
        CHECK(r.e.faceless == 3);
        Cells none;
        none.num_vertices = 3;
        r = normal_error(none, 1, A, A);
        REQUIRE(r.status == STM_OK);
        CHECK(std::isnan(r.e.mean_deg));
        CHECK(r.e.faceless == 3);
    }
    SECTION("a collapsed decoded triangle gives zero normals, left out of the statistics")
    {
        // Two separate triangles; in frame 1 the decoded first one collapses onto a
        // point, the second turns by 90 degrees.
        Cells c;
        c.num_vertices = 6;
        c.add({0, 1, 2});
        c.add({3, 4, 5});
        std::vector<float> tri0 = {0, 0, 0, 1, 0, 0, 0, 1, 0};
        std::vector<float> tri1 = {5, 0, 0, 6, 0, 0, 5, 1, 0};
        std::vector<float> A, B;
        for (int f = 0; f < 2; f++) {
            A.insert(A.end(), tri0.begin(), tri0.end());
            A.insert(A.end(), tri1.begin(), tri1.end());
        }
        B = A;
        for (int k = 0; k < 9; k++)
            B[18 + k] = 0.5f; // frame 1, triangle 0: one point
        const double centre[3] = {5, 0, 0};
        std::vector<float> turned = rotated(tri1, 90, 1, 0, 0, centre);
        std::copy(turned.begin(), turned.end(), B.begin() + 27);
        Result r = normal_error(c, 2, A, B);
        REQUIRE(r.status == STM_OK);
        CHECK(r.e.degenerate == 3);
        CHECK(r.e.counted == 9);
        CHECK(r.e.faceless == 0);
        CHECK(r.e.mean_deg == Approx(3 * 90.0 / 9).margin(1e-5));
        CHECK(r.e.max_deg == Approx(90.0).margin(1e-5));
    }
    SECTION("normals that cancel exactly are zero too")
    {
        // The same triangle twice, once each way round: every vertex sum is 0 in both
        // animations.
        Cells c;
        c.num_vertices = 3;
        c.add({0, 1, 2});
        c.add({0, 2, 1});
        std::vector<float> A = {0, 0, 0, 1, 0, 0, 0, 1, 0};
        std::vector<float> B = {0, 0, 0, 1, 0, 0.5f, 0, 1, 0};
        Result r = normal_error(c, 1, A, B);
        REQUIRE(r.status == STM_OK);
        CHECK(r.e.degenerate == 3);
        CHECK(r.e.counted == 0);
        CHECK(std::isnan(r.e.mean_deg));
    }
}

TEST_CASE("normal error rejects invalid arguments and leaves the result untouched",
          "[metrics][normals]")
{
    const stm_status bad = STM_ERROR_INVALID_ARGUMENT;
    const uint32_t offsets[] = {0, 3}, tri[] = {0, 1, 2}, far_tri[] = {0, 1, 3};
    const uint8_t tri_type[] = {STM_CELL_TRIANGLE}, unknown[] = {2}, quad_type[] = {9};
    std::vector<float> A = {0, 0, 0, 1, 0, 0, 0, 1, 0}, B(A);
    stm_normal_error e;
    e.mean_deg = -1;
    auto call = [&](uint32_t V, uint64_t F, const float *a, const float *b, size_t n,
                    const uint8_t *types, const uint32_t *offs, const uint32_t *conn,
                    stm_normal_error *out) {
        return stm_metric_normal_error(V, F, a, b, n, types, offs, conn, nullptr, out);
    };
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, offsets, tri, nullptr) == bad);
    CHECK(call(3, 1, nullptr, B.data(), 1, tri_type, offsets, tri, &e) == bad);
    CHECK(call(3, 1, A.data(), nullptr, 1, tri_type, offsets, tri, &e) == bad);
    CHECK(call(0, 1, A.data(), B.data(), 1, tri_type, offsets, tri, &e) == bad);
    CHECK(call(3, 0, A.data(), B.data(), 1, tri_type, offsets, tri, &e) == bad);
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, nullptr, tri, &e) == bad);
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, offsets, nullptr, &e) == bad);
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, offsets, far_tri, &e) == bad);
    CHECK(call(3, 1, A.data(), B.data(), 1, unknown, offsets, tri, &e) == bad);
    CHECK(call(3, 1, A.data(), B.data(), 1, quad_type, offsets, tri, &e) == bad);
    const uint32_t bad_offsets[] = {1, 3};
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, bad_offsets, tri, &e) == bad);
    B[4] = std::nanf("");
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, offsets, tri, &e) == bad);
    B[4] = INFINITY;
    CHECK(call(3, 1, A.data(), B.data(), 1, tri_type, offsets, tri, &e) == bad);
    // 3 V F floats beyond size_t.
    CHECK(call(3, UINT64_MAX / 4, A.data(), A.data(), 1, tri_type, offsets, tri, &e) == bad);
    CHECK(e.mean_deg == -1);
}

TEST_CASE("normal error frees every allocation also when one fails", "[metrics][normals]")
{
    std::mt19937 rng(29);
    // Triangles and a tetrahedron, so that the boundary-face table is allocated too.
    Cells c = triangle_grid(4);
    std::vector<uint8_t> types(c.count(), STM_CELL_TRIANGLE);
    c.types = types;
    c.add({0, 1, 4, 5}, STM_CELL_TETRA);
    std::vector<float> A = wavy_sheet(4, 3), B = perturbed(A, 0.05f, rng);
    Result expected = normal_error(c, 3, A, B);
    REQUIRE(expected.status == STM_OK);

    CountingAllocator counter;
    stm_allocator hooks = {counting_alloc, counting_free, &counter};
    Result ok = normal_error(c, 3, A, B, &hooks);
    REQUIRE(ok.status == STM_OK);
    CHECK(ok.e.mean_deg == expected.e.mean_deg);
    CHECK(counter.live == 0);
    const long allocations = counter.calls;
    REQUIRE(allocations >= 6);
    for (long fail_at = 0; fail_at < allocations; fail_at++) {
        CountingAllocator failing;
        failing.fail_at = fail_at;
        stm_allocator failing_hooks = {counting_alloc, counting_free, &failing};
        Result r = normal_error(c, 3, A, B, &failing_hooks);
        INFO("allocation " << fail_at << " of " << allocations << " fails");
        CHECK(r.status == STM_ERROR_OUT_OF_MEMORY);
        CHECK(r.e.mean_deg == -1.0);
        CHECK(failing.live == 0);
    }
}
