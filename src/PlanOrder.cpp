#include "transformable/PlanOrder.h"

#include <tbb/parallel_for.h>

#include <chrono>
#include <functional>
#include <limits>
#include <queue>
#include <stdexcept>

namespace transformable {

OrderResult planOrder(int n, const std::function<double(unsigned long long)>& cost) {
    if (n < 1 || n > 24) throw std::invalid_argument("planOrder: 1 to 24 groups");
    const auto start = std::chrono::steady_clock::now();
    OrderResult r;
    const unsigned long long all = (1ull << n) - 1;
    r.nodes = size_t(all + 1);
    r.edges = size_t(n) * (r.nodes / 2);
    r.nodeCost.resize(r.nodes);
    tbb::parallel_for(size_t(0), r.nodes, [&](size_t v) { r.nodeCost[v] = cost(v); });

    std::vector<double> dist(r.nodes, std::numeric_limits<double>::infinity());
    std::vector<int> via(r.nodes, -1);  // group flipped to reach the node
    using Item = std::pair<double, unsigned long long>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
    dist[0] = 0.0;
    open.push({0.0, 0});
    while (!open.empty()) {
        const auto [d, v] = open.top();
        open.pop();
        if (d > dist[v]) continue;
        if (v == all) break;
        for (int g = 0; g < n; ++g) {
            if (v & (1ull << g)) continue;  // groups only move forward, from 0 to 1
            const unsigned long long w = v | (1ull << g);
            const double nd = d + r.nodeCost[w];
            if (nd < dist[w]) {
                dist[w] = nd;
                via[w] = g;
                open.push({nd, w});
            }
        }
    }
    for (unsigned long long v = all; v != 0; v &= ~(1ull << via[v])) r.order.insert(r.order.begin(), via[v]);
    r.pathCost = dist[all];
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

double selfCollisionCost(const Solid& source, const Labeling& labeling, const KinematicTree& tree,
                         unsigned long long bits) {
    PartQuery q;
    q.source = &source;
    q.labeling = &labeling;
    q.transforms = tree.pose(bits);
    const PartFigures f = measureParts(q);
    const size_t n = labeling.labels();
    double sum = 0.0;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) sum += f.overlap[i * n + j];
    return sum;
}

}  // namespace transformable
