#include "rigcast/app/head_joint.h"

#include <Eigen/Geometry>

#include "rigcast/core/closest_name.h"

namespace rigcast {
namespace {

// The rotation part of an affine transform (scale and shear taken out).
Eigen::Quaterniond rotation_of(const Eigen::Affine3d& t) {
  Eigen::Matrix3d r, scale;
  t.computeRotationScaling(&r, &scale);
  return Eigen::Quaterniond(r).normalized();
}

// The head joint's local rotation per frame, turned by the actor's head rotation (`head`,
// mesh space of `mesh_node`): world rotation H J_rest, as the joint's parent sees it.
Expected<RotationChannel> head_channel(const Character& c, const std::string& joint,
                                       const std::string& field, int mesh_node,
                                       const std::vector<Eigen::Quaterniond>& head) {
  const int n = c.find_node(joint);
  if (n < 0) {
    std::vector<std::string> names;
    for (const CharacterNode& node : c.nodes) names.push_back(node.name);
    const std::string near = closest_name(joint, names);
    return InvalidInput(c.file + ": " + field + " '" + joint +
                        "': expected a node of the character, found none of that name" +
                        (near.empty() ? "" : " (did you mean '" + near + "'?)"));
  }
  const Eigen::Quaterniond m = rotation_of(node_world_transform(c, mesh_node));
  const Eigen::Quaterniond j = rotation_of(node_world_transform(c, n));
  const Eigen::Quaterniond rest = c.nodes[n].rotation;
  RotationChannel ch;
  ch.node = n;
  ch.values.resize(4, static_cast<Eigen::Index>(head.size()));
  for (size_t f = 0; f < head.size(); ++f) {
    const Eigen::Quaterniond world = m * head[f] * m.inverse();
    const Eigen::Quaterniond local = (rest * (j.inverse() * world * j)).normalized();
    ch.values.col(static_cast<Eigen::Index>(f)) << local.x(), local.y(), local.z(), local.w();
  }
  return ch;
}

}  // namespace

Status add_head_channel(const RetargetRig& rig, const std::string& joint, const std::string& field,
                        const ClipReport& report, AnimationClip& clip) {
  const Character& c = *rig.character;
  const CharacterMesh& mesh = c.meshes[rig.binding.mesh];
  if (report.head_rotation.empty() || mesh.nodes.empty())
    return InvalidInput(field + " needs the head motion the map's stabilize takes out; " +
                        rig.map->file + " stabilises nothing");
  auto ch = head_channel(c, joint, field, mesh.nodes[0], report.head_rotation);
  if (!ch.ok()) return ch.status();
  clip.rotations.push_back(std::move(*ch));
  return Status::Ok();
}

}  // namespace rigcast
