#pragma once
//! Export of the mechanism to MuJoCo: an MJCF model (XML text) of eq. 3 that MuJoCo 2.2 loads.
//!
//! The model (docs/model.md, "Export to MuJoCo"): MuJoCo's world frame is the tripod frame O, gravity
//! (0, 0, -g); a body `gripper` with slide joints `x`, `y`, `z` carries the mass m + payload at M; a body
//! `base` with the hinge `phi` about x carries the point mass m_A at A; links 1-4 are the spatial tendons
//! `link1`..`link4` between sites at their hinges, each driven by a motor actuator `F1`..`F4` (gear 1,
//! force = ctrl [N], F > 0 extending the link). qpos = (x, y, z, phi) and the tendon lengths are the link
//! lengths; MuJoCo's qacc under ctrl = F is forward_dynamics(). No contacts, damping, armature or
//! limits (the ranges are written with limited="false", for information).

#include <string>

#include "tripod/result.hpp"
#include "tripod/robot.hpp"

namespace tripod {

//! The MJCF text of robot r with `payload` [kg] added to the mass at M. Fails (invalid_argument) for a
//! payload that is not a mass in [0, kPhysical.mass_max] kg (robot.hpp). Does no I/O: the caller writes the text.
Outcome<std::string> mjcf_model(const Robot& r, double payload = 0);

}  // namespace tripod
