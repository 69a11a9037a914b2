// The ground-truth file (schema "eyeray.truth/1", docs/ground-truth.md): self-contained, it
// repeats the resolved camera, eye and LEDs alongside every computed quantity.
#pragma once

#include <nlohmann/json.hpp>

#include "eyeray/scene/scene.hpp"
#include "eyeray/truth/ground_truth.hpp"

namespace eyeray::exchange {

inline constexpr const char* truth_schema = "eyeray.truth/1";

nlohmann::json ellipse_to_json(const truth::Ellipse& e);
/// `second`: the second eye's truth of a head with two eyes, written under "second_eye"
/// (its eye, eyelids, points, axes, pupil, iris, limbus and glints; null with one eye).
nlohmann::json truth_to_json(const scene::Scene& scene, const std::string& eye_preset,
                             const truth::GroundTruth& truth, const truth::GroundTruth* second = nullptr);

/// truth.json's "motion" (docs/motion.md): the exposure's timing, the motion as resolved, and
/// per eye the pupil ellipse at the start and end, its mean centre (global shutter) or each
/// row's ellipse (rolling shutter), the Fick angles and the angular speed at the truth's time.
/// `face_keys`: the number of the face's key poses used.
nlohmann::json motion_truth_to_json(const scene::MotionDescription& motion, const scene::MotionTruth& truth,
                                    int face_keys);

}  // namespace eyeray::exchange
