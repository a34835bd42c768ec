//! The skinned WebXR hand (see `assets/PROVENANCE.md`), posed by linear-blend skinning.
//!
//! The glTF file stores all 25 joints flat under the armature; the kinematic chains
//! (wrist → metacarpal → proximal → intermediate → distal → tip, the thumb without an
//! intermediate) are rebuilt here from the WebXR joint names. Joint axes follow the WebXR Hand
//! Input spec: a bone runs along its joint's −z, +y points out of the back of the hand, so
//! flexion is a rotation about the joint's x axis and spread one about its y axis.

use nalgebra::{Matrix4, Point3, Rotation3, Vector3};

/// The joints of the skeleton, in the order every joint list of the product uses.
pub const JOINT_NAMES: [&str; 25] = [
    "wrist",
    "thumb-metacarpal",
    "thumb-phalanx-proximal",
    "thumb-phalanx-distal",
    "thumb-tip",
    "index-finger-metacarpal",
    "index-finger-phalanx-proximal",
    "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal",
    "index-finger-tip",
    "middle-finger-metacarpal",
    "middle-finger-phalanx-proximal",
    "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal",
    "middle-finger-tip",
    "ring-finger-metacarpal",
    "ring-finger-phalanx-proximal",
    "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal",
    "ring-finger-tip",
    "pinky-finger-metacarpal",
    "pinky-finger-phalanx-proximal",
    "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal",
    "pinky-finger-tip",
];

/// The fingers, in the order their joints are listed.
pub const FINGERS: [&str; 5] = [
    "thumb",
    "index-finger",
    "middle-finger",
    "ring-finger",
    "pinky-finger",
];

/// Joints of a long finger from its root; the thumb has no intermediate phalanx.
const FINGER_JOINTS: [&str; 5] = [
    "metacarpal",
    "phalanx-proximal",
    "phalanx-intermediate",
    "phalanx-distal",
    "tip",
];

/// Why the embedded mesh could not be used (only a corrupted build can hit this).
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    #[error("hand mesh is not a readable glTF binary: {0}")]
    Gltf(#[from] gltf::Error),
    #[error("hand mesh lacks {0}")]
    Missing(String),
}

/// Joint rotations of one articulation, in each joint's own frame (radians).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JointAngles {
    /// `(joint name, rotation about x = flexion, rotation about y = spread / opposition, about z = roll)`
    pub rotations: Vec<(String, Vector3<f64>)>,
}

/// The hand mesh with its skeleton, ready to be posed.
#[derive(Debug, Clone)]
pub struct HandModel {
    rest_vertices: Vec<Point3<f64>>,
    skin_joints: Vec<[u16; 4]>,
    skin_weights: Vec<[f64; 4]>,
    triangles: Vec<[u32; 3]>,
    names: Vec<String>,
    parent: Vec<Option<usize>>,
    rest_global: Vec<Matrix4<f64>>,
    /// Each joint's rest transform in its parent's frame (the root's: its rest transform).
    rest_local: Vec<Matrix4<f64>>,
    /// Each finger's joints from its root, in [`FINGERS`] order.
    chains: Vec<Vec<usize>>,
    wrist: usize,
    /// Each joint's place in [`JOINT_NAMES`].
    order: Vec<Option<usize>>,
    inverse_bind: Vec<Matrix4<f64>>,
}

/// A posed hand: vertex and joint positions in the model frame.
#[derive(Debug, Clone)]
pub struct PosedHand {
    pub vertices: Vec<Point3<f64>>,
    pub joints: Vec<Point3<f64>>,
}

impl HandModel {
    /// Loads the mesh compiled into the library.
    pub fn embedded() -> Result<Self, MeshError> {
        Self::from_glb(crate::assets::HAND_MESH_GLB)
    }

    pub fn from_glb(bytes: &[u8]) -> Result<Self, MeshError> {
        let gltf = gltf::Gltf::from_slice(bytes)?;
        let missing = |what: &str| MeshError::Missing(what.to_owned());
        let blob = gltf
            .blob
            .as_deref()
            .ok_or_else(|| missing("its binary chunk"))?;
        // Everything lives in the GLB's own binary chunk.
        let buffer =
            |b: gltf::Buffer<'_>| matches!(b.source(), gltf::buffer::Source::Bin).then_some(blob);
        let doc = &gltf.document;
        let skin = doc.skins().next().ok_or_else(|| missing("a skin"))?;
        let mesh = doc.meshes().next().ok_or_else(|| missing("a mesh"))?;
        let primitive = mesh
            .primitives()
            .next()
            .ok_or_else(|| missing("a primitive"))?;
        let reader = primitive.reader(buffer);
        let rest_vertices: Vec<Point3<f64>> = reader
            .read_positions()
            .ok_or_else(|| missing("vertex positions"))?
            .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
            .collect();
        let skin_joints: Vec<[u16; 4]> = reader
            .read_joints(0)
            .ok_or_else(|| missing("JOINTS_0"))?
            .into_u16()
            .collect();
        let skin_weights: Vec<[f64; 4]> = reader
            .read_weights(0)
            .ok_or_else(|| missing("WEIGHTS_0"))?
            .into_f32()
            .map(|w| {
                let sum: f32 = w.iter().sum();
                w.map(|x| f64::from(x / sum))
            })
            .collect();
        let indices: Vec<u32> = reader
            .read_indices()
            .ok_or_else(|| missing("indices"))?
            .into_u32()
            .collect();
        let triangles = indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect();
        let skin_reader = skin.reader(buffer);
        let inverse_bind: Vec<Matrix4<f64>> = skin_reader
            .read_inverse_bind_matrices()
            .ok_or_else(|| missing("inverse bind matrices"))?
            .map(|m| Matrix4::from_fn(|r, c| f64::from(m[c][r])))
            .collect();
        let names: Vec<String> = skin
            .joints()
            .map(|j| j.name().unwrap_or_default().to_owned())
            .collect();
        // Joints are siblings under the armature, which has no transform: node TRS = armature space.
        let rest_global: Vec<Matrix4<f64>> = skin
            .joints()
            .map(|j| Matrix4::from_fn(|r, c| f64::from(j.transform().matrix()[c][r])))
            .collect();
        let index_of = |name: &str| names.iter().position(|n| n == name);
        let wrist = index_of("wrist").ok_or_else(|| missing("joint wrist"))?;
        let chains: Vec<Vec<usize>> = FINGERS
            .iter()
            .map(|finger| {
                FINGER_JOINTS
                    .iter()
                    .filter_map(|joint| index_of(&format!("{finger}-{joint}")))
                    .collect()
            })
            .collect();
        let mut parent = vec![None; names.len()];
        for chain in &chains {
            let mut previous = wrist;
            for &j in chain {
                parent[j] = Some(previous);
                previous = j;
            }
        }
        let order = names
            .iter()
            .map(|n| JOINT_NAMES.iter().position(|name| name == n))
            .collect();
        let rest_local = (0..names.len())
            .map(|j| match parent[j] {
                None => rest_global[j],
                Some(p) => {
                    rest_global[p]
                        .try_inverse()
                        .unwrap_or_else(Matrix4::identity)
                        * rest_global[j]
                }
            })
            .collect();
        let model = Self {
            rest_local,
            chains,
            wrist,
            order,
            rest_vertices,
            skin_joints,
            skin_weights,
            triangles,
            names,
            parent,
            rest_global,
            inverse_bind,
        };
        for name in JOINT_NAMES {
            model
                .joint(name)
                .ok_or_else(|| missing(&format!("joint {name}")))?;
        }
        Ok(model)
    }

    /// The joints of `posed` in [`JOINT_NAMES`] order (all of them exist: checked at load).
    pub fn joints_in_order(&self, posed: &PosedHand) -> Vec<Point3<f64>> {
        JOINT_NAMES
            .iter()
            .map(|name| {
                self.joint(name)
                    .map_or_else(Point3::origin, |j| posed.joints[j])
            })
            .collect()
    }

    /// Index of a joint by its WebXR name.
    pub fn joint(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    pub fn joint_names(&self) -> &[String] {
        &self.names
    }

    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    pub fn vertex_count(&self) -> usize {
        self.rest_vertices.len()
    }

    /// Skins the mesh with `angles` applied at their joints (children follow their parents).
    pub fn pose(&self, angles: &JointAngles) -> PosedHand {
        let n = self.names.len();
        let mut local_rotation = vec![Matrix4::identity(); n];
        for (name, xyz) in &angles.rotations {
            if let Some(j) = self.joint(name) {
                let r = Rotation3::from_axis_angle(&Vector3::x_axis(), xyz.x)
                    * Rotation3::from_axis_angle(&Vector3::y_axis(), xyz.y)
                    * Rotation3::from_axis_angle(&Vector3::z_axis(), xyz.z);
                local_rotation[j] = r.to_homogeneous();
            }
        }
        // Parents come before children along every chain, so one pass in chain order works.
        let mut posed: Vec<Option<Matrix4<f64>>> = vec![None; n];
        fn resolve(
            m: &HandModel,
            j: usize,
            rot: &[Matrix4<f64>],
            posed: &mut [Option<Matrix4<f64>>],
        ) -> Matrix4<f64> {
            if let Some(g) = posed[j] {
                return g;
            }
            let g = match m.parent[j] {
                None => m.rest_global[j] * rot[j],
                Some(p) => resolve(m, p, rot, posed) * m.rest_local[j] * rot[j],
            };
            posed[j] = Some(g);
            g
        }
        let global: Vec<Matrix4<f64>> = (0..n)
            .map(|j| resolve(self, j, &local_rotation, &mut posed))
            .collect();
        self.skinned(&global)
    }

    /// The mesh and joints of the skeleton whose joints' posed (armature-space) transforms are
    /// `global`, one per joint.
    fn skinned(&self, global: &[Matrix4<f64>]) -> PosedHand {
        let skinning: Vec<Matrix4<f64>> = global
            .iter()
            .zip(&self.inverse_bind)
            .map(|(g, inverse_bind)| g * inverse_bind)
            .collect();
        let vertices = self
            .rest_vertices
            .iter()
            .zip(self.skin_joints.iter().zip(&self.skin_weights))
            .map(|(v, (joints, weights))| {
                let h = v.to_homogeneous();
                let mut out = Vector3::zeros();
                for (&j, &w) in joints.iter().zip(weights) {
                    if w > 0.0 {
                        out += (skinning[j as usize] * h).xyz() * w;
                    }
                }
                Point3::from(out)
            })
            .collect();
        let joints = global
            .iter()
            .map(|g| Point3::new(g[(0, 3)], g[(1, 3)], g[(2, 3)]))
            .collect();
        PosedHand { vertices, joints }
    }

    /// The hand whose finger bones point where `targets` (every joint in [`JOINT_NAMES`]
    /// order, armature space) say, its palm as it rests: along each finger from the root, every
    /// joint but the four long fingers' metacarpals is turned (by the shortest turn, no roll)
    /// so that its bone points from where the chain put the joint to its child's target. Bone
    /// lengths stay the mesh's; a target set of a smaller or larger hand gives this hand with
    /// its fingers bent the same way.
    pub fn reaching(&self, targets: &[Point3<f64>]) -> PosedHand {
        let mut global: Vec<Matrix4<f64>> = self.rest_global.clone();
        for (finger, chain) in FINGERS.iter().zip(&self.chains) {
            let mut parent = self.wrist;
            for (k, &j) in chain.iter().enumerate() {
                let mut g = global[parent] * self.rest_local[j];
                let turns = *finger == "thumb" || k > 0;
                let child = chain.get(k + 1).filter(|_| turns);
                let target = child.and_then(|&c| Some((c, targets.get(self.order[c]?)?)));
                if let Some((child, target)) = target {
                    let bone = self.rest_local[child].fixed_view::<3, 1>(0, 3).into_owned();
                    let at = Point3::new(g[(0, 3)], g[(1, 3)], g[(2, 3)]);
                    let frame = g.fixed_view::<3, 3>(0, 0).into_owned();
                    let wanted = frame.transpose() * (target - at);
                    if let Some(turn) = Rotation3::rotation_between(&bone, &wanted) {
                        g *= turn.to_homogeneous();
                    }
                }
                global[j] = g;
                parent = j;
            }
        }
        self.skinned(&global)
    }
}

impl PosedHand {
    /// The hand centre: midpoint of the middle- and ring-finger roots.
    pub fn center(&self, model: &HandModel) -> Point3<f64> {
        let at = |name: &str| {
            model
                .joint(name)
                .map_or_else(Point3::origin, |j| self.joints[j])
        };
        nalgebra::center(
            &at("middle-finger-phalanx-proximal"),
            &at("ring-finger-phalanx-proximal"),
        )
    }

    /// Position of a named joint.
    pub fn joint(&self, model: &HandModel, name: &str) -> Option<Point3<f64>> {
        model.joint(name).map(|j| self.joints[j])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_embedded_mesh_loads_with_its_skeleton() {
        let m = HandModel::embedded().unwrap();
        assert_eq!(m.vertex_count(), 1360);
        assert_eq!(m.joint_names().len(), 25);
        assert_eq!(m.triangles().len(), 6942 / 3);
    }

    #[test]
    fn reaching_a_posed_hands_own_joints_gives_that_hand_back() {
        let m = HandModel::embedded().unwrap();
        let mut angles = JointAngles::default();
        for (name, flex) in [
            ("index-finger-phalanx-proximal", 0.9),
            ("index-finger-phalanx-intermediate", 1.1),
            ("middle-finger-phalanx-proximal", 0.4),
            ("pinky-finger-phalanx-distal", 0.7),
            ("thumb-metacarpal", 0.5),
        ] {
            angles
                .rotations
                .push((name.to_owned(), Vector3::new(flex, 0.2 * flex, 0.0)));
        }
        let posed = m.pose(&angles);
        let targets = m.joints_in_order(&posed);
        let reached = m.reaching(&targets);
        let worst = m
            .joints_in_order(&reached)
            .iter()
            .zip(&targets)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "a joint is {worst} m from its target");
        // the rest pose's joints give the rest pose
        let rest = m.pose(&JointAngles::default());
        let again = m.reaching(&m.joints_in_order(&rest));
        let moved = again
            .vertices
            .iter()
            .zip(&rest.vertices)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(moved < 1e-6, "{moved}");
    }

    #[test]
    fn the_rest_pose_reproduces_the_bind_pose() {
        let m = HandModel::embedded().unwrap();
        let posed = m.pose(&JointAngles::default());
        let max = posed
            .vertices
            .iter()
            .zip(&m.rest_vertices)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(max < 1e-5, "rest pose moved a vertex by {max} m");
    }
}
