// Joint planners for tests that need a plan to collide: swapped in through
// AnimateOptions::planJointWith or RunOptions::planJointWith.
#pragma once

#include "transformable/PlanMotion.h"

#include <glm/gtc/quaternion.hpp>

namespace testutil {

// Sends every joint round a half turn about x, whatever the seed: the parts swing through
// their neighbours, and the plan says approximate.
inline transformable::JointPlan halfTurnDetour(const transformable::JointProblem& p, const transformable::PlannerOptions&) {
    using namespace transformable;
    JointPlan plan;
    plan.status = PlanStatus::Approximate;
    JointState away = p.start;
    away.rotation = glm::normalize(glm::angleAxis(3.0, glm::dvec3(1.0, 0.0, 0.0)) * p.start.rotation);
    plan.path = {p.start, away, p.goal};
    return plan;
}

}  // namespace testutil
