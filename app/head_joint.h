// The actor's head motion on a joint of the character: the rotation the map's stabilisation
// takes out of a take (ClipReport::head_rotation), put back on a head or neck joint as a
// rotation channel, so a speaking character is not frozen from the neck up.
#pragma once

#include <string>

#include "rigcast/core/status.h"
#include "rigcast/retarget/pipeline.h"
#include "rigcast/rig/animation_clip.h"

namespace rigcast {

// Appends to `clip` the rotation channel of node `joint`: its rest rotation turned, in world
// space, by the head rotation in `report` (mesh space of the rig's bound mesh). `field` names
// where the joint came from in messages ("option 'head_joint'", "map.json: head_joint").
// Errors: no node of that name (with the nearest one), or no head motion (the map stabilises
// nothing).
Status add_head_channel(const RetargetRig& rig, const std::string& joint, const std::string& field,
                        const ClipReport& report, AnimationClip& clip);

}  // namespace rigcast
