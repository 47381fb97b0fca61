// A plain grid A* in C++: the reference `dragonpath bench` measures the plugin's A* against
// (issue 18: "A* expansions/s with the paper's costs ... plain grid A* in C++").
//
// A box of nx × ny × nz cells, a share of them blocked at random, 6- or 26-connected moves
// priced by their Euclidean length, the Euclidean heuristic (admissible and consistent), a
// binary heap (std::push_heap / pop_heap on a vector kept between searches) with lazy
// deletion, one 16-byte search state per cell (g, parent, search numbers: as the plugin's
// `Node`) reused between searches, and the path walked back from the goal into a vector (as
// the plugin returns it). Expansions are counted as the plugin counts them: a cell taken from
// the heap and closed, the goal not.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <functional>
#include <utility>
#include <vector>

namespace {

struct Rng {
    uint64_t s;
    uint64_t next() {
        // splitmix64
        uint64_t z = (s += 0x9E3779B97F4A7C15ull);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return z ^ (z >> 31);
    }
    double unit() { return double(next() >> 11) * (1.0 / 9007199254740992.0); }
};

}  // namespace

// noexcept: an exception (bad_alloc) must not unwind into the Rust caller; it terminates.
extern "C" uint64_t dp_cpp_grid_astar(uint32_t nx, uint32_t ny, uint32_t nz, double blocked_share,
                                      uint32_t connectivity, uint32_t searches, uint64_t seed,
                                      double* seconds, uint32_t* found,
                                      uint64_t* cells_on_paths) noexcept {
    const size_t n = size_t(nx) * ny * nz;
    Rng rng{seed};
    std::vector<uint8_t> blocked(n);
    std::vector<uint32_t> open_cells;
    for (size_t i = 0; i < n; ++i) {
        blocked[i] = rng.unit() < blocked_share;
        if (!blocked[i]) open_cells.push_back(uint32_t(i));
    }
    struct Move {
        int dx, dy, dz;
        float cost;
    };
    std::vector<Move> moves;
    for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
                int k = std::abs(dx) + std::abs(dy) + std::abs(dz);
                if (k == 0 || (connectivity == 6 && k != 1)) continue;
                moves.push_back({dx, dy, dz, std::sqrt(float(k))});
            }
    struct Node {
        float g;
        uint32_t parent, seen, closed;
    };
    std::vector<Node> node(n, Node{0.0f, 0, 0, 0});
    std::vector<uint32_t> path;
    uint64_t expansions = 0, path_cells = 0;
    uint32_t now = 0, ok = 0;
    using Entry = std::pair<float, uint32_t>;
    std::vector<Entry> heap;
    const auto later = std::greater<Entry>();
    std::vector<std::pair<uint32_t, uint32_t>> pairs;
    for (uint32_t s = 0; s < searches && !open_cells.empty(); ++s)
        pairs.push_back({open_cells[rng.next() % open_cells.size()],
                         open_cells[rng.next() % open_cells.size()]});
    auto t0 = std::chrono::steady_clock::now();
    for (auto [start, goal] : pairs) {
        ++now;
        heap.clear();
        const int gx = int(goal % nx), gy = int(goal / nx % ny), gz = int(goal / (size_t(nx) * ny));
        auto h = [&](int x, int y, int z) {
            float a = float(x - gx), b = float(y - gy), c = float(z - gz);
            return std::sqrt(a * a + b * b + c * c);
        };
        node[start] = Node{0.0f, start, now, 0};
        heap.push_back({h(int(start % nx), int(start / nx % ny), int(start / (size_t(nx) * ny))), start});
        while (!heap.empty()) {
            std::pop_heap(heap.begin(), heap.end(), later);
            const uint32_t u = heap.back().second;
            heap.pop_back();
            Node& nu = node[u];
            if (nu.closed == now) continue;
            nu.closed = now;
            if (u == goal) {
                ++ok;
                path.clear();
                for (uint32_t k = goal; k != start; k = node[k].parent) path.push_back(k);
                path.push_back(start);
                path_cells += path.size();
                break;
            }
            const float gu = nu.g;
            ++expansions;
            const int x = int(u % nx), y = int(u / nx % ny), z = int(u / (size_t(nx) * ny));
            for (const Move& m : moves) {
                const int vx = x + m.dx, vy = y + m.dy, vz = z + m.dz;
                if (vx < 0 || vy < 0 || vz < 0 || vx >= int(nx) || vy >= int(ny) || vz >= int(nz))
                    continue;
                const uint32_t v = uint32_t((size_t(vz) * ny + vy) * nx + vx);
                Node& nv = node[v];
                if (blocked[v] || nv.closed == now) continue;
                const float gv = gu + m.cost;
                if (nv.seen != now || gv < nv.g) {
                    nv.g = gv;
                    nv.parent = u;
                    nv.seen = now;
                    heap.push_back({gv + h(vx, vy, vz), v});
                    std::push_heap(heap.begin(), heap.end(), later);
                }
            }
        }
    }
    *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    *found = ok;
    *cells_on_paths = path_cells;
    return expansions;
}
