// PlanOrder.h: level 1 of the motion planning (paper 3.3, docs/design.md decision 10).
//
// In: the number n of joint groups and a cost for every pose, a node of the hypercube of
// the 2^n group states (bit g set: group g at its target). Out: the cheapest path from the
// source pose (all 0) to the transformed pose (all 1) that flips one bit per step, found by
// Dijkstra with the cost of the node entered as the edge weight; its flips are the order in
// which the groups move. `selfCollisionCost` is the paper's node cost: the self-collision
// volume of that pose from the volume engine.
#pragma once

#include "transformable/Kinematics.h"
#include "transformable/Volume.h"

#include <functional>
#include <vector>

namespace transformable {

struct OrderResult {
    std::vector<int> order;          // groups in the order they move
    std::vector<double> nodeCost;    // cost of every node (2^n)
    double pathCost = 0.0;           // sum of the costs of the nodes entered
    size_t nodes = 0;                // 2^n
    size_t edges = 0;                // n 2^(n-1)
    double seconds = 0.0;
};

// At most 24 groups (16 M nodes).
OrderResult planOrder(int groups, const std::function<double(unsigned long long bits)>& cost);

// Σ over unordered part pairs of V(Wi(Pi) ∩ Wj(Pj)) for the pose `bits` of `tree`.
double selfCollisionCost(const Solid& source, const Labeling& labeling, const KinematicTree& tree,
                         unsigned long long bits);

}  // namespace transformable
