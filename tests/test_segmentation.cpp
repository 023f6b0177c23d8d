// The adaptive spatio-temporal segmentation (Sections 4.1-4.5) on controlled
// synthetic animations whose answer is known, plus its properties on the real data:
// where the temporal cut lands, which vertices the clustering puts together, the
// block cases I-IV, Algorithm 1's convergence, where Algorithm 2 ends a segment,
// eta-rings, and determinism with threads.
#include "test_support.hpp"

extern "C" {
#include "paper/adaptive.h"
}

#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <map>

using namespace stmtest;

namespace {

// A strip of nx x ny vertices on [0,1] x [0,0.2] whose parts are joined by hinges at
// the given x positions.  Part p (between hinge p-1 and hinge p) turns by
// angle(p, frame) about the hinge line to its left; a narrow zone around each hinge
// blends the two sides (as skinning does), so only the edges there change length.
struct Strip {
    Animation anim;
    std::vector<uint32_t> part;  // ground truth: the part of every vertex
    std::vector<bool> rigid;     // outside every blend zone (in a rigid part)
};

enum class Motion { hinge_starts, steady_translation, static_mesh, hinge_steady_rotation,
                    two_hinges };

double blend(double x, double at, double half)
{
    return std::min(1.0, std::max(0.0, (x - (at - half)) / (2 * half)));
}

Strip make_strip(Motion motion, uint64_t frames, uint32_t start = 9, uint32_t nx = 40,
                 uint32_t ny = 8)
{
    Strip s;
    Animation &a = s.anim;
    a.num_vertices = nx * ny;
    a.num_frames = frames;
    for (uint32_t j = 0; j + 1 < ny; j++)
        for (uint32_t i = 0; i + 1 < nx; i++) {
            uint32_t v = j * nx + i;
            const uint32_t tri[6] = {v, v + 1, v + nx + 1, v, v + nx + 1, v + nx};
            for (int k = 0; k < 2; k++) {
                a.cell_types.push_back(STM_CELL_TRIANGLE);
                a.connectivity.insert(a.connectivity.end(), tri + 3 * k, tri + 3 * k + 3);
                a.cell_offsets.push_back((uint32_t)a.connectivity.size());
            }
        }
    const std::vector<double> hinges =
        motion == Motion::two_hinges ? std::vector<double>{1.0 / 3, 2.0 / 3}
                                     : std::vector<double>{0.5};
    const double half = 0.05;
    s.part.resize(a.num_vertices);
    s.rigid.resize(a.num_vertices);
    for (uint32_t j = 0; j < ny; j++)
        for (uint32_t i = 0; i < nx; i++) {
            double x = i / double(nx - 1);
            uint32_t p = 0;
            bool rigid = true;
            for (double h : hinges) {
                p += x > h;
                rigid = rigid && std::fabs(x - h) > half;
            }
            s.part[j * nx + i] = p;
            s.rigid[j * nx + i] = rigid;
        }
    a.xyz.resize(frames * 3 * a.num_vertices);
    for (uint64_t f = 0; f < frames; f++) {
        const double t = double(f) - double(start);
        for (uint32_t j = 0; j < ny; j++)
            for (uint32_t i = 0; i < nx; i++) {
                double x = i / double(nx - 1), y = 0.2 * j / double(ny - 1), z = 0.0;
                switch (motion) {
                case Motion::steady_translation:
                    x += 0.01 * f;
                    y += 0.002 * f;
                    break;
                case Motion::static_mesh:
                    break;
                case Motion::hinge_starts:
                case Motion::hinge_steady_rotation:
                case Motion::two_hinges: {
                    // Each hinge turns everything right of it (blended), the last
                    // hinge first: a chain, as a skeleton's joints move a limb.
                    double rate = motion == Motion::hinge_starts ? 3.0 : 2.0;
                    double px = x, pz = z;
                    for (size_t h = hinges.size(); h-- > 0;) {
                        double angle = t > 0 ? (h + 1) * rate * t * M_PI / 180.0 : 0.0;
                        if (motion == Motion::two_hinges && h == 1)
                            angle = -angle;  // the parts turn differently
                        double w = blend(i / double(nx - 1), hinges[h], half);
                        double dx = px - hinges[h], dz = pz;
                        double ca = std::cos(w * angle), sa = std::sin(w * angle);
                        px = hinges[h] + ca * dx - sa * dz;
                        pz = sa * dx + ca * dz;
                    }
                    x = px;
                    z = pz;
                    break;
                }
                }
                float *p = &a.xyz[(f * a.num_vertices + j * nx + i) * 3];
                p[0] = float(x);
                p[1] = float(y);
                p[2] = float(z);
            }
    }
    return s;
}

// Adjusted Rand index of two labelings (Hubert & Arabie).
double adjusted_rand(const std::vector<uint32_t> &a, const std::vector<uint32_t> &b)
{
    std::map<std::pair<uint32_t, uint32_t>, double> joint;
    std::map<uint32_t, double> ra, rb;
    for (size_t i = 0; i < a.size(); i++) {
        joint[{a[i], b[i]}] += 1;
        ra[a[i]] += 1;
        rb[b[i]] += 1;
    }
    auto c2 = [](double n) { return n * (n - 1) / 2; };
    double sj = 0, sa = 0, sb = 0, n = double(a.size());
    for (auto &kv : joint)
        sj += c2(kv.second);
    for (auto &kv : ra)
        sa += c2(kv.second);
    for (auto &kv : rb)
        sb += c2(kv.second);
    double expected = sa * sb / c2(n), maximum = (sa + sb) / 2;
    return maximum == expected ? 1.0 : (sj - expected) / (maximum - expected);
}

stm__frames_view view_of(const Animation &a, uint32_t first, uint32_t frames)
{
    return stm__frames_view{a.frame(first), 3 * (size_t)a.num_vertices, frames, a.num_vertices};
}

struct Graph {
    stm__mem mem;
    stm__graph g;
    explicit Graph(const Animation &a)
    {
        stm__mem_init(&mem, nullptr);
        REQUIRE(stm__graph_build(&mem, &g, a.num_vertices, a.cell_types.size(),
                                 a.cell_types.data(), a.cell_offsets.data(),
                                 a.connectivity.data()) == STM_OK);
    }
    ~Graph() { stm__graph_free(&mem, &g); }
};

struct SegmentFacts {
    uint64_t first;
    uint32_t frames, seg_case, groups;
    std::vector<uint32_t> labels;
};

std::vector<SegmentFacts> segments_of(const std::vector<uint8_t> &bytes)
{
    stm_decoder *dec;
    REQUIRE(stm_decoder_create(&dec, nullptr) == STM_OK);
    REQUIRE(stm_decoder_open_memory(dec, bytes.data(), bytes.size()) == STM_OK);
    std::vector<SegmentFacts> out(stm_decoder_num_segments(dec));
    for (uint32_t s = 0; s < out.size(); s++) {
        uint64_t bytes_of;
        uint32_t codec;
        REQUIRE(stm_decoder_segment_info(dec, s, &out[s].first, &out[s].frames, &bytes_of,
                                         &out[s].seg_case, &codec, &out[s].groups) == STM_OK);
        out[s].labels.resize(stm_decoder_num_vertices(dec));
        REQUIRE(stm_decoder_segment_labels(dec, s, out[s].labels.data()) == STM_OK);
    }
    stm_decoder_free(dec);
    return out;
}

}  // namespace

TEST_CASE("the initial temporal cut lands within w frames of a hinge starting to move",
          "[segmentation][cut]")
{
    const uint32_t w = 5;
    for (uint32_t start : {6u, 9u, 12u}) {
        Strip s = make_strip(Motion::hinge_starts, 20, start);
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        char detail[STM__DETAIL_SIZE] = "";
        stm__frames_view v = view_of(s.anim, 0, 20);
        stm__cut_result cut;
        REQUIRE(stm__temporal_cut(&mem, &v, w, 0.0, &cut, detail) == STM_OK);
        INFO("motion starts at frame " << start << ": |tau_init| " << cut.tau_init << ", b "
                                       << cut.b << ", MMD " << cut.mmd << ", p "
                                       << cut.p_value);
        REQUIRE(cut.distinct);
        CHECK(cut.tau_init + w >= start);
        CHECK(cut.tau_init <= start + w);
        CHECK(cut.tau_init == cut.b + w);  // Section 4.1: |tau_init| = b + w
    }
}

TEST_CASE("one steady motion is not cut: every block is case I", "[segmentation][cut]")
{
    for (Motion m : {Motion::steady_translation, Motion::static_mesh}) {
        Strip s = make_strip(m, 95);
        stm__mem mem;
        stm__mem_init(&mem, nullptr);
        char detail[STM__DETAIL_SIZE] = "";
        stm__frames_view v = view_of(s.anim, 0, 20);
        stm__cut_result cut;
        REQUIRE(stm__temporal_cut(&mem, &v, 5, 0.0, &cut, detail) == STM_OK);
        CHECK_FALSE(cut.distinct);
        CHECK(cut.tau_init == 20);
        auto bytes = encode(s.anim, {{STM_PARAM_OMEGA, 0.999}});
        auto segs = segments_of(bytes);
        // gamma_init = 20: four blocks of 20 and the last 15 frames.
        REQUIRE(segs.size() == 5);
        for (auto &seg : segs) {
            CHECK(seg.seg_case == 1);
            CHECK(seg.groups == 1);
        }
        CHECK(segs.back().frames == 15);
        CHECK(kg_error(s.anim, decode_all(bytes)) <= 100 * std::sqrt(1 - 0.999) + 1e-3);
    }
}

TEST_CASE("the clustering and grouping separate rigid parts on hinges",
          "[segmentation][clustering]")
{
    for (Motion m : {Motion::hinge_starts, Motion::two_hinges}) {
        const uint32_t parts = m == Motion::two_hinges ? 3 : 2;
        Strip s = make_strip(m, 20, 4);
        Graph graph(s.anim);
        char detail[STM__DETAIL_SIZE] = "";
        stm__frames_view v = view_of(s.anim, 0, 16);
        std::vector<uint32_t> cluster(s.anim.num_vertices), group(s.anim.num_vertices);
        uint32_t num_clusters = 0, num_groups = 0;
        REQUIRE(stm__vertex_clustering(&graph.mem, &v, &graph.g, 0.2, cluster.data(),
                                       &num_clusters, detail) == STM_OK);
        stm__grouping_stats stats;
        REQUIRE(stm__cluster_grouping(&graph.mem, &v, cluster.data(), num_clusters, parts,
                                      0.99, group.data(), &num_groups, &stats,
                                      detail) == STM_OK);
        // The blend zones around the hinges bend: their vertices belong to neither
        // rigid part, so the parts are compared on the rigid vertices.
        std::vector<uint32_t> got, truth;
        for (uint32_t i = 0; i < s.anim.num_vertices; i++)
            if (s.rigid[i]) {
                got.push_back(group[i]);
                truth.push_back(s.part[i]);
            }
        double ari = adjusted_rand(got, truth);
        INFO(parts << " parts: " << num_clusters << " clusters, " << num_groups
                   << " groups, ARI " << ari << ", " << stats.iterations << " passes");
        CHECK(num_groups == parts);
        CHECK(ari >= 0.9);
        CHECK(stats.converged);
        // Every cluster lies inside one group (groups are unions of clusters).
        std::map<uint32_t, uint32_t> group_of_cluster;
        for (uint32_t i = 0; i < s.anim.num_vertices; i++) {
            auto it = group_of_cluster.emplace(cluster[i], group[i]).first;
            CHECK(it->second == group[i]);
        }
    }
}

TEST_CASE("Algorithm 1 converges and its result depends only on the input",
          "[segmentation][clustering][data]")
{
    for (const char *name : {"samba", "robot-dance", "cow"}) {
        DYNAMIC_SECTION(name)
        {
            Animation a = load_dataset(name, 20);
            Graph graph(a);
            char detail[STM__DETAIL_SIZE] = "";
            stm__frames_view v = view_of(a, 0, 12);
            std::vector<uint32_t> cluster(a.num_vertices), g1(a.num_vertices),
                g2(a.num_vertices);
            uint32_t nc = 0, n1 = 0, n2 = 0;
            REQUIRE(stm__vertex_clustering(&graph.mem, &v, &graph.g, 0.2, cluster.data(), &nc,
                                           detail) == STM_OK);
            // Every vertex is in a cluster, and ids are dense.
            CHECK(*std::max_element(cluster.begin(), cluster.end()) + 1 == nc);
            stm__grouping_stats s1, s2;
            REQUIRE(stm__cluster_grouping(&graph.mem, &v, cluster.data(), nc, 4, 0.99,
                                          g1.data(), &n1, &s1, detail) == STM_OK);
            REQUIRE(stm__cluster_grouping(&graph.mem, &v, cluster.data(), nc, 4, 0.99,
                                          g2.data(), &n2, &s2, detail) == STM_OK);
            INFO(nc << " clusters, " << n1 << " groups, " << s1.iterations << " passes");
            CHECK(s1.converged);
            CHECK(s1.iterations < STM__GROUPING_MAX_ITERATIONS);
            CHECK(n1 >= 1);
            CHECK(n1 <= 4);
            CHECK(g1 == g2);
            CHECK(*std::max_element(g1.begin(), g1.end()) + 1 == n1);
        }
    }
}

namespace {

// Section 4.3's input, made to order: a planar n x n grid on [-1,1]^2 turning rigidly
// about its centre by 10 degrees a frame.  Centred per frame and axis, every window of
// L frames of any vertex set then has the same Gram matrix, so the same number of
// components (two at omega 0.99).  The grid is cut into bands of columns, one vertex
// group each; from frame change[b] on, band b also lifts out of the plane in a
// travelling wave of the given amplitude: a non-rigid motion, one more component.
// change[b] = never: band b only turns.
const uint32_t never = UINT32_MAX;

struct Turning {
    uint32_t V = 0, frames = 0;
    std::vector<float> xyz;
    std::vector<std::vector<uint32_t>> bands;
    stm__frames_view view() const { return {xyz.data(), 3 * (size_t)V, frames, V}; }
};

Turning turning_grid(uint32_t frames, const std::vector<uint32_t> &change,
                     double amplitude = 0.5, uint32_t n = 12)
{
    Turning m;
    m.V = n * n;
    m.frames = frames;
    m.bands.resize(change.size());
    std::vector<uint32_t> band_of(m.V);
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = 0; i < n; i++) {
            band_of[j * n + i] = (uint32_t)(i * change.size() / n);
            m.bands[band_of[j * n + i]].push_back(j * n + i);
        }
    for (uint32_t t = 0; t < frames; t++) {
        const double a = 10.0 * t * M_PI / 180.0, ca = std::cos(a), sa = std::sin(a);
        for (uint32_t v = 0; v < m.V; v++) {
            const double x = -1 + 2.0 * (v % n) / (n - 1), y = -1 + 2.0 * (v / n) / (n - 1);
            const uint32_t c = change[band_of[v]];
            const double z = t >= c ? amplitude * std::sin(3 * y + 2 * x + 0.5 * (t - c)) : 0;
            m.xyz.push_back(float(ca * x - sa * y));
            m.xyz.push_back(float(sa * x + ca * y));
            m.xyz.push_back(float(z));
        }
    }
    return m;
}

struct Alg2 {
    uint32_t tau;
    int changed;
};

// Runs Algorithm 2 on the groups `groups` of m's frames.
Alg2 temporal_segmentation(const Turning &m, const std::vector<std::vector<uint32_t>> &groups,
                           uint32_t window, double omega = 0.99, uint32_t threads = 1)
{
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    char detail[STM__DETAIL_SIZE] = "";
    std::vector<const uint32_t *> members;
    std::vector<uint32_t> counts;
    for (const auto &g : groups) {
        members.push_back(g.data());
        counts.push_back((uint32_t)g.size());
    }
    const stm__frames_view view = m.view();
    Alg2 r{0, -1};
    REQUIRE(stm__temporal_segmentation(&mem, &view, (uint32_t)groups.size(), members.data(),
                                       counts.data(), window, omega, threads, &r.tau,
                                       &r.changed, detail) == STM_OK);
    return r;
}

std::vector<std::vector<uint32_t>> one_group(const Turning &m)
{
    std::vector<uint32_t> all(m.V);
    for (uint32_t v = 0; v < m.V; v++)
        all[v] = v;
    return {all};
}

}  // namespace

TEST_CASE("Algorithm 2 ends the segment where a rigid turn becomes a wave",
          "[segmentation][temporal]")
{
    // Window of 8 frames in 40: the window ending at frame c is the first to hold a
    // frame of the wave, and the segment is frames [0, c).  c = 8 is the first window
    // that slides, c = 39 the last.
    for (uint32_t c : {8u, 13u, 27u, 39u}) {
        INFO("the wave starts at frame " << c);
        const Turning m = turning_grid(40, {c});
        const Alg2 r = temporal_segmentation(m, one_group(m), 8);
        CHECK(r.tau == c);
        CHECK(r.changed == 1);
    }
}

TEST_CASE("Algorithm 2 gives the whole view, unchanged, for a steady motion",
          "[segmentation][temporal]")
{
    const Turning turn = turning_grid(40, {never});
    for (double omega : {0.99, 0.999})
        for (uint32_t window : {2u, 8u, 20u, 39u}) {
            INFO("window " << window << ", omega " << omega);
            const Alg2 r = temporal_segmentation(turn, one_group(turn), window, omega);
            CHECK(r.tau == 40);
            CHECK(r.changed == 0);
        }
    // The count is the number of components at omega, not the rank: a wave of 1e-4
    // holds far less than 1 % of the energy and changes nothing at omega = 0.99.
    const Turning faint = turning_grid(40, {20}, 1e-4);
    const Alg2 r = temporal_segmentation(faint, one_group(faint), 8, 0.99);
    CHECK(r.tau == 40);
    CHECK(r.changed == 0);
}

TEST_CASE("Algorithm 2 ends at the earliest change of any group, with any thread count",
          "[segmentation][temporal][threads]")
{
    struct Case {
        std::vector<uint32_t> change;
        uint32_t tau;
    };
    const std::vector<Case> cases = {
        {{never, 30, 14, 22, never, 17}, 14},
        {{30, 25, never, 12}, 12},  // the earliest in the last group
        {{9, never, never}, 9},     // ... and in the first
        {{never, never, never, never}, 40},
    };
    for (const Case &c : cases) {
        const Turning m = turning_grid(40, c.change);
        for (uint32_t threads : {1u, 2u, 4u, 7u}) {
            INFO(c.change.size() << " groups, " << threads << " threads");
            const Alg2 r = temporal_segmentation(m, m.bands, 8, 0.99, threads);
            CHECK(r.tau == c.tau);
            CHECK(r.changed == (c.tau < 40));
        }
    }
}

TEST_CASE("Algorithm 2 gives the same segment with 1 and 4 threads on real groups",
          "[segmentation][temporal][threads][data]")
{
    for (const char *name : {"samba", "robot-dance"}) {
        DYNAMIC_SECTION(name)
        {
            Animation a = load_dataset(name, 50);
            Graph graph(a);
            char detail[STM__DETAIL_SIZE] = "";
            const uint32_t window = 12;
            stm__frames_view first = view_of(a, 0, window);
            std::vector<uint32_t> cluster(a.num_vertices), group(a.num_vertices);
            uint32_t nc = 0, ng = 0;
            REQUIRE(stm__vertex_clustering(&graph.mem, &first, &graph.g, 0.2, cluster.data(),
                                           &nc, detail) == STM_OK);
            stm__grouping_stats stats;
            REQUIRE(stm__cluster_grouping(&graph.mem, &first, cluster.data(), nc, 4, 0.99,
                                          group.data(), &ng, &stats, detail) == STM_OK);
            REQUIRE(ng >= 2);  // there is something to run in parallel
            std::vector<std::vector<uint32_t>> own(ng);
            for (uint32_t v = 0; v < a.num_vertices; v++)
                own[group[v]].push_back(v);
            std::vector<const uint32_t *> members;
            std::vector<uint32_t> counts;
            for (const auto &g : own) {
                members.push_back(g.data());
                counts.push_back((uint32_t)g.size());
            }
            stm__frames_view all = view_of(a, 0, (uint32_t)a.num_frames);
            uint32_t tau1 = 0, tau4 = 0;
            int changed1 = -1, changed4 = -1;
            REQUIRE(stm__temporal_segmentation(&graph.mem, &all, ng, members.data(),
                                               counts.data(), window, 0.99, 1, &tau1,
                                               &changed1, detail) == STM_OK);
            REQUIRE(stm__temporal_segmentation(&graph.mem, &all, ng, members.data(),
                                               counts.data(), window, 0.99, 4, &tau4,
                                               &changed4, detail) == STM_OK);
            INFO(ng << " groups: tau " << tau1 << ", changed " << changed1);
            CHECK(tau4 == tau1);
            CHECK(changed4 == changed1);
            CHECK(tau1 >= window);
            CHECK(tau1 <= a.num_frames);
            CHECK(changed1 == (tau1 < a.num_frames));
        }
    }
}

TEST_CASE("Algorithm 2's window length and group edge cases", "[segmentation][temporal]")
{
    const Turning m = turning_grid(40, {10});
    const auto all = one_group(m);
    SECTION("a window that cannot slide: the whole view, unchanged")
    {
        for (uint32_t window : {0u, 40u, 41u, 1000u}) {
            INFO("window " << window);
            const Alg2 r = temporal_segmentation(m, all, window);
            CHECK(r.tau == 40);
            CHECK(r.changed == 0);
        }
    }
    SECTION("a window one frame shorter than the view slides once")
    {
        // One frame of the wave among 39: a larger one, to hold 1 % of the energy.
        const Turning last = turning_grid(40, {39}, 1.0);
        Alg2 r = temporal_segmentation(last, all, 39);
        CHECK(r.tau == 39);
        CHECK(r.changed == 1);
        const Turning turn = turning_grid(40, {never});
        r = temporal_segmentation(turn, all, 39);
        CHECK(r.tau == 40);
        CHECK(r.changed == 0);
    }
    SECTION("a one-frame window always has one component")
    {
        const Alg2 r = temporal_segmentation(m, all, 1);
        CHECK(r.tau == 40);
        CHECK(r.changed == 0);
    }
    SECTION("no group, an empty group, a group of one vertex")
    {
        Alg2 r = temporal_segmentation(m, {}, 8);
        CHECK(r.tau == 40);
        CHECK(r.changed == 0);
        // A vertex alone is its own centroid: no energy, no component, no change.
        r = temporal_segmentation(m, {{}, {5}}, 8);
        CHECK(r.tau == 40);
        CHECK(r.changed == 0);
        // They do not hide the change of a group beside them.
        r = temporal_segmentation(m, {{}, {5}, all[0]}, 8, 0.99, 4);
        CHECK(r.tau == 10);
        CHECK(r.changed == 1);
    }
}

TEST_CASE("a long steady phase after a change gives case III, then case IV reusing the "
          "grouping",
          "[segmentation][cases]")
{
    Strip s = make_strip(Motion::hinge_steady_rotation, 200, 9);
    auto bytes = encode(s.anim, {{STM_PARAM_OMEGA, 0.99}});
    auto segs = segments_of(bytes);
    REQUIRE(segs.size() >= 3);
    CHECK(segs[0].seg_case == 3);
    CHECK(segs[0].frames == 50);  // gamma_max
    for (size_t i = 1; i < segs.size(); i++) {
        INFO("segment " << i);
        CHECK(segs[i].seg_case == 4);
        CHECK(segs[i].labels == segs[0].labels);  // case IV reuses the grouping
    }
    CHECK(segs[0].groups >= 2);
    CHECK(kg_error(s.anim, decode_all(bytes)) <= 100 * std::sqrt(1 - 0.99) + 1e-3);
}

TEST_CASE("case II: a boundary before gamma_max starts a fresh segmentation",
          "[segmentation][cases]")
{
    Strip s = make_strip(Motion::hinge_starts, 120, 9);
    auto segs = segments_of(encode(s.anim, {}));
    REQUIRE(!segs.empty());
    CHECK(segs[0].seg_case == 2);
    CHECK(segs[0].frames < 50);
    CHECK(segs[0].groups >= 2);
    uint64_t next = 0;
    for (size_t i = 0; i < segs.size(); i++) {
        CHECK(segs[i].first == next);
        next += segs[i].frames;
        CHECK(segs[i].frames <= 50);
        // Case IV only follows III or IV.
        if (segs[i].seg_case == 4)
            CHECK((i > 0 && (segs[i - 1].seg_case == 3 || segs[i - 1].seg_case == 4)));
    }
    CHECK(next == 120);
}

TEST_CASE("eta-rings hold the group and its neighbours within eta edges",
          "[segmentation][eta]")
{
    Strip s = make_strip(Motion::static_mesh, 1);
    Graph graph(s.anim);
    const uint32_t V = s.anim.num_vertices, nx = 40;
    std::vector<uint32_t> group(V);
    for (uint32_t v = 0; v < V; v++)
        group[v] = (v % nx) < 20 ? 0 : 1;  // left and right halves
    for (uint32_t eta : {0u, 1u, 2u}) {
        uint32_t *fit[2];
        uint32_t num_fit[2];
        REQUIRE(stm__eta_rings(&graph.mem, &graph.g, group.data(), 2, eta, fit, num_fit) ==
                STM_OK);
        // Column distance along the grid's rows is the edge distance across the cut.
        for (uint32_t g = 0; g < 2; g++) {
            std::vector<uint32_t> expected;
            for (uint32_t v = 0; v < V; v++) {
                uint32_t col = v % nx;
                uint32_t dist = g == 0 ? (col < 20 ? 0 : col - 19) : (col >= 20 ? 0 : 20 - col);
                if (dist <= eta)
                    expected.push_back(v);
            }
            CHECK(std::vector<uint32_t>(fit[g], fit[g] + num_fit[g]) == expected);
        }
        stm__eta_rings_free(&graph.mem, fit, 2);
    }
}

TEST_CASE("a group smaller than its eta-ring keeps at most 3 |V_g| components within omega",
          "[segmentation][eta]")
{
    // Three far-apart vertices fitted with 40 others over 30 frames: the fitted basis
    // needs many components to keep omega of the group's energy, the group's 9 rows
    // (rank 6 once centred) never more than 9.
    Animation a = load_dataset("samba", 30);
    stm__mem mem;
    stm__mem_init(&mem, nullptr);
    char detail[STM__DETAIL_SIZE] = "";
    stm__frames_view v = view_of(a, 0, 30);
    std::vector<uint32_t> own = {20, 4000, 9000}, fit = own;
    for (uint32_t i = 1; i <= 40; i++)
        fit.push_back(i * 240 + 7);
    std::sort(fit.begin(), fit.end());
    for (double omega : {0.99, 0.999999, 1.0}) {
        stm__pca_group g;
        REQUIRE(stm__pca_fit(&mem, &v, own.data(), 3, fit.data(), (uint32_t)fit.size(), omega,
                             &g, detail) == STM_OK);
        INFO("omega " << omega << ": k " << g.k);
        CHECK(g.k <= 9);
        double err = 0, energy = 0;
        for (uint32_t t = 0; t < 30; t++)
            for (uint32_t r = 0; r < 9; r++) {
                double x = a.frame(t)[3 * own[r / 3] + r % 3], c = g.centre[3 * t + r % 3];
                double y = c;
                for (uint32_t j = 0; j < g.k; j++)
                    y += double(g.score[j * g.n + r]) * g.coeff[t * g.k + j];
                err += (x - y) * (x - y);
                energy += (x - c) * (x - c);
            }
        CHECK(energy > 0);
        CHECK(err <= (1 - omega) * energy * 1.0001 + 1e-9 * energy);
        stm__pca_group_free(&mem, &g);
    }
}

TEST_CASE("the file is the same with one thread and with several", "[segmentation][threads]")
{
    Strip s = make_strip(Motion::two_hinges, 90, 7);
    Animation robot = load_dataset("robot-dance");
    for (const Animation *a : {&s.anim, &robot}) {
        auto one = encode(*a, {{STM_PARAM_THREADS, 1}});
        auto segs = segments_of(one);
        uint32_t max_groups = 0;
        for (auto &seg : segs)
            max_groups = std::max(max_groups, seg.groups);
        CHECK(max_groups >= 2);  // there is something to run in parallel
        CHECK(encode(*a, {{STM_PARAM_THREADS, 2}}) == one);
        CHECK(encode(*a, {{STM_PARAM_THREADS, 7}}) == one);
    }
}

TEST_CASE("short sequences and short last blocks encode and decode within the bound",
          "[segmentation][cases]")
{
    Strip s = make_strip(Motion::hinge_starts, 73, 3);
    for (uint64_t frames : {1u, 2u, 5u, 8u, 9u, 10u, 21u, 24u, 51u, 73u}) {
        Animation a = s.anim;
        a.num_frames = frames;
        a.xyz.resize(frames * 3 * a.num_vertices);
        auto bytes = encode(a, {{STM_PARAM_OMEGA, 0.999}}, 4);
        auto segs = segments_of(bytes);
        uint64_t covered = 0;
        for (auto &seg : segs)
            covered += seg.frames;
        INFO(frames << " frames, " << segs.size() << " segments");
        CHECK(covered == frames);
        CHECK(kg_error(a, decode_all(bytes)) <= 100 * std::sqrt(1 - 0.999) * 1.001 + 1e-3);
    }
}

TEST_CASE("vertices without edges and several components are clustered",
          "[segmentation][clustering]")
{
    // Two strips side by side (two components) plus 5 vertices in no cell.
    Strip s = make_strip(Motion::hinge_starts, 30, 4, 20, 5);
    Animation a = s.anim;
    const uint32_t V0 = a.num_vertices;
    Animation b;
    b.num_vertices = 2 * V0 + 5;
    b.num_frames = a.num_frames;
    b.cell_types = a.cell_types;
    b.cell_types.insert(b.cell_types.end(), a.cell_types.begin(), a.cell_types.end());
    b.connectivity = a.connectivity;
    for (uint32_t id : a.connectivity)
        b.connectivity.push_back(id + V0);
    b.cell_offsets = {0};
    for (size_t c = 0; c < b.cell_types.size(); c++)
        b.cell_offsets.push_back(uint32_t(3 * (c + 1)));
    b.xyz.resize(b.num_frames * 3 * b.num_vertices);
    for (uint64_t f = 0; f < b.num_frames; f++)
        for (uint32_t v = 0; v < b.num_vertices; v++)
            for (int k = 0; k < 3; k++) {
                float base = v < 2 * V0 ? a.xyz[(f * V0 + v % V0) * 3 + k] : 0.1f * (v - 2 * V0);
                b.xyz[(f * b.num_vertices + v) * 3 + k] =
                    base + (v >= V0 ? (k == 1 ? 1.0f : 0.0f) : 0.0f);
            }
    Graph graph(b);
    char detail[STM__DETAIL_SIZE] = "";
    stm__frames_view v = view_of(b, 0, 12);
    std::vector<uint32_t> cluster(b.num_vertices);
    uint32_t nc = 0;
    REQUIRE(stm__vertex_clustering(&graph.mem, &v, &graph.g, 0.2, cluster.data(), &nc,
                                   detail) == STM_OK);
    CHECK(*std::max_element(cluster.begin(), cluster.end()) + 1 == nc);
    // No cluster spans the two strips; the isolated vertices share one cluster.
    for (uint32_t i = 0; i < V0; i++)
        for (uint32_t j = V0; j < 2 * V0; j += 7)
            CHECK(cluster[i] != cluster[j]);
    for (uint32_t i = 2 * V0; i < b.num_vertices; i++)
        CHECK(cluster[i] == cluster[2 * V0]);
    auto bytes = encode(b, {{STM_PARAM_OMEGA, 0.999}});
    CHECK(kg_error(b, decode_all(bytes)) <= 100 * std::sqrt(1 - 0.999) * 1.001 + 1e-3);
}
