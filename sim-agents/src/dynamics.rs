//! Rigid-body dynamics of a serial arm for control, from the URDF: forward kinematics, geometric
//! Jacobians, the recursive Newton-Euler algorithm (inverse dynamics, gravity, Coriolis and
//! centrifugal terms) and the composite-rigid-body algorithm (mass matrix), in Featherstone's
//! spatial algebra. Spatial vectors are `[angular; linear]`.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Matrix6, Translation3, UnitQuaternion, Vector3, Vector6};

/// How a chain joint moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the axis.
    Revolute,
    /// Translation along the axis.
    Prismatic,
}

/// One movable joint of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint frame.
    pub axis: Vector3<f64>,
    /// Pose of the joint frame (at q = 0) in the previous body's frame.
    pub parent_from_joint: Isometry3<f64>,
    /// Lower and upper position limits (rad or m; infinite for continuous joints).
    pub limits: [f64; 2],
    /// Largest torque or force.
    pub effort: f64,
}

/// Spatial inertia of a body about its frame origin, `[[I_o, m c^], [m c^T, m 1]]`.
pub type SpatialInertia = Matrix6<f64>;

/// A serial chain: movable joints, the body each moves, and the fixed end-effector offset.
#[derive(Debug, Clone, PartialEq)]
pub struct Chain {
    /// Movable joints, base to tip.
    pub joints: Vec<ChainJoint>,
    /// Spatial inertia of the body moved by each joint, in that joint's frame.
    pub inertias: Vec<SpatialInertia>,
    /// Pose of the end-effector frame in the last joint's frame.
    pub tip: Isometry3<f64>,
}

/// Skew-symmetric cross-product matrix.
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Spatial inertia of a rigid body of `mass` with its CoM at `com` and rotational inertia
/// `inertia_com` about the CoM (both in the frame the result is expressed in).
pub fn spatial_inertia(mass: f64, com: &Vector3<f64>, inertia_com: &Matrix3<f64>) -> SpatialInertia {
    let c = skew(com);
    let mut s = Matrix6::zeros();
    s.fixed_view_mut::<3, 3>(0, 0).copy_from(&(inertia_com + mass * c * c.transpose()));
    s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(mass * c));
    s.fixed_view_mut::<3, 3>(3, 0).copy_from(&(mass * c.transpose()));
    s.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Matrix3::identity() * mass));
    s
}

/// Motion transform `child_X_parent` for `parent_from_child`.
pub fn motion_transform(parent_from_child: &Isometry3<f64>) -> Matrix6<f64> {
    let r_t = parent_from_child.rotation.to_rotation_matrix().matrix().transpose();
    let p = parent_from_child.translation.vector;
    let mut x = Matrix6::zeros();
    x.fixed_view_mut::<3, 3>(0, 0).copy_from(&r_t);
    x.fixed_view_mut::<3, 3>(3, 3).copy_from(&r_t);
    x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-r_t * skew(&p)));
    x
}

/// Re-expresses a spatial inertia given in frame B in frame A, with `a_from_b`.
pub fn transform_inertia(a_from_b: &Isometry3<f64>, inertia_in_b: &SpatialInertia) -> SpatialInertia {
    let x = motion_transform(a_from_b); // b_X_a
    x.transpose() * inertia_in_b * x
}

fn crm(v: &Vector6<f64>) -> Matrix6<f64> {
    let w = skew(&Vector3::new(v[0], v[1], v[2]));
    let u = skew(&Vector3::new(v[3], v[4], v[5]));
    let mut m = Matrix6::zeros();
    m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
    m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
    m.fixed_view_mut::<3, 3>(3, 0).copy_from(&u);
    m
}

fn crf(v: &Vector6<f64>) -> Matrix6<f64> {
    -crm(v).transpose()
}

impl ChainJoint {
    /// Pose of the moved body's frame in the joint's parent frame at position `q`.
    pub fn parent_from_body(&self, q: f64) -> Isometry3<f64> {
        let motion = match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&nalgebra::Unit::new_normalize(self.axis), q),
            ),
            JointKind::Prismatic => {
                Isometry3::from_parts(Translation3::from(self.axis * q), UnitQuaternion::identity())
            }
        };
        self.parent_from_joint * motion
    }

    /// Motion subspace `S` in the moved body's frame.
    pub fn subspace(&self) -> Vector6<f64> {
        let a = self.axis;
        match self.kind {
            JointKind::Revolute => Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
            JointKind::Prismatic => Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
        }
    }
}

impl Chain {
    /// Number of degrees of freedom.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// Length from the first joint to the end effector along the chain's joint origins, m (the
    /// arm's reach when stretched).
    pub fn length_m(&self) -> f64 {
        self.joints.iter().skip(1).map(|j| j.parent_from_joint.translation.vector.norm()).sum::<f64>()
            + self.tip.translation.vector.norm()
    }

    /// Pose of every moved body in the chain base frame, base to tip.
    pub fn body_poses(&self, q: &[f64]) -> Vec<Isometry3<f64>> {
        self.at(q).poses
    }

    /// The chain at `q`: each joint's transform computed once, for the kinematics and dynamics
    /// below (a controller asks for several of them at the same `q` every step).
    pub fn at(&self, q: &[f64]) -> PosedChain<'_> {
        let mut t = Isometry3::identity();
        let mut poses = Vec::with_capacity(self.dof());
        let mut xs = Vec::with_capacity(self.dof());
        for (j, &qi) in self.joints.iter().zip(q) {
            let parent_from_body = j.parent_from_body(qi);
            t *= parent_from_body;
            poses.push(t);
            xs.push(motion_transform(&parent_from_body));
        }
        PosedChain { chain: self, poses, xs }
    }

    /// End-effector pose in the chain base frame.
    pub fn forward_kinematics(&self, q: &[f64]) -> Isometry3<f64> {
        self.at(q).forward_kinematics()
    }

    /// Geometric Jacobian of the end-effector point in the base frame: rows 0-2 linear velocity,
    /// rows 3-5 angular velocity.
    pub fn jacobian(&self, q: &[f64]) -> DMatrix<f64> {
        self.at(q).jacobian()
    }

    /// Inverse dynamics by RNEA: the joint torques for `q, qd, qdd` with gravity `gravity_in_base`
    /// (m/s^2, in the chain base frame, e.g. (0, 0, -9.81)).
    pub fn rnea(&self, q: &[f64], qd: &[f64], qdd: &[f64], gravity_in_base: &Vector3<f64>) -> DVector<f64> {
        self.at(q).rnea(qd, qdd, gravity_in_base)
    }

    /// Gravity torques `G(q)`.
    pub fn gravity(&self, q: &[f64], gravity_in_base: &Vector3<f64>) -> DVector<f64> {
        self.at(q).gravity(gravity_in_base)
    }

    /// Coriolis and centrifugal torques `C(q, qd) qd`.
    pub fn coriolis(&self, q: &[f64], qd: &[f64]) -> DVector<f64> {
        self.at(q).coriolis(qd)
    }

    /// Joint-space mass matrix by CRBA.
    pub fn mass_matrix(&self, q: &[f64]) -> DMatrix<f64> {
        self.at(q).mass_matrix()
    }

    /// Kinetic energy `qd^T M qd / 2` plus potential energy of every body in `gravity_in_base`.
    pub fn energy(&self, q: &[f64], qd: &[f64], gravity_in_base: &Vector3<f64>) -> f64 {
        let posed = self.at(q);
        let m = posed.mass_matrix();
        let v = DVector::from_column_slice(qd);
        let kinetic = 0.5 * (v.transpose() * &m * &v)[0];
        let potential: f64 = posed
            .poses
            .iter()
            .zip(&self.inertias)
            .map(|(t, i)| {
                let mass = i[(3, 3)];
                if mass <= 0.0 {
                    return 0.0;
                }
                // m c^ sits in the upper-right block: c from its skew entries.
                let mc = Vector3::new(i[(2, 4)], i[(0, 5)], i[(1, 3)]);
                let com = t * nalgebra::Point3::from(mc / mass);
                -mass * gravity_in_base.dot(&com.coords)
            })
            .sum();
        kinetic + potential
    }
}

/// A [`Chain`] at one configuration ([`Chain::at`]): every body's pose in the base frame and
/// every joint's motion transform, computed once.
#[derive(Debug, Clone)]
pub struct PosedChain<'a> {
    chain: &'a Chain,
    /// Pose of every moved body in the chain base frame, base to tip.
    poses: Vec<Isometry3<f64>>,
    /// Motion transform `body_X_parent` of every joint.
    xs: Vec<Matrix6<f64>>,
}

impl PosedChain<'_> {
    /// End-effector pose in the chain base frame.
    pub fn forward_kinematics(&self) -> Isometry3<f64> {
        self.poses.last().copied().unwrap_or_else(Isometry3::identity) * self.chain.tip
    }

    /// Geometric Jacobian of the end-effector point in the base frame: rows 0-2 linear velocity,
    /// rows 3-5 angular velocity.
    pub fn jacobian(&self) -> DMatrix<f64> {
        let p_ee = self.forward_kinematics().translation.vector;
        let mut jac = DMatrix::zeros(6, self.chain.dof());
        for (i, (j, t)) in self.chain.joints.iter().zip(&self.poses).enumerate() {
            let z = t.rotation * j.axis.normalize();
            let p = t.translation.vector;
            let (lin, ang) = match j.kind {
                JointKind::Revolute => (z.cross(&(p_ee - p)), z),
                JointKind::Prismatic => (z, Vector3::zeros()),
            };
            for k in 0..3 {
                jac[(k, i)] = lin[k];
                jac[(k + 3, i)] = ang[k];
            }
        }
        jac
    }

    /// Inverse dynamics by RNEA: the joint torques for `qd, qdd` with gravity `gravity_in_base`
    /// (m/s^2, in the chain base frame).
    pub fn rnea(&self, qd: &[f64], qdd: &[f64], gravity_in_base: &Vector3<f64>) -> DVector<f64> {
        let chain = self.chain;
        let n = chain.dof();
        let mut fs: Vec<Vector6<f64>> = Vec::with_capacity(n);
        let mut v_prev = Vector6::zeros();
        let g = gravity_in_base;
        let mut a_prev = Vector6::new(0.0, 0.0, 0.0, -g.x, -g.y, -g.z);
        for i in 0..n {
            let j = &chain.joints[i];
            let x = &self.xs[i];
            let s = j.subspace();
            let v = x * v_prev + s * qd[i];
            let a = x * a_prev + s * qdd[i] + crm(&v) * s * qd[i];
            let inertia = &chain.inertias[i];
            fs.push(inertia * a + crf(&v) * inertia * v);
            v_prev = v;
            a_prev = a;
        }
        let mut tau = DVector::zeros(n);
        for i in (0..n).rev() {
            tau[i] = chain.joints[i].subspace().dot(&fs[i]);
            if i > 0 {
                let f = self.xs[i].transpose() * fs[i];
                fs[i - 1] += f;
            }
        }
        tau
    }

    /// Gravity torques `G(q)`.
    pub fn gravity(&self, gravity_in_base: &Vector3<f64>) -> DVector<f64> {
        let z = vec![0.0; self.chain.dof()];
        self.rnea(&z, &z, gravity_in_base)
    }

    /// Coriolis and centrifugal torques `C(q, qd) qd`.
    pub fn coriolis(&self, qd: &[f64]) -> DVector<f64> {
        let z = vec![0.0; self.chain.dof()];
        self.rnea(qd, &z, &Vector3::zeros())
    }

    /// Joint-space mass matrix by CRBA.
    pub fn mass_matrix(&self) -> DMatrix<f64> {
        let chain = self.chain;
        let n = chain.dof();
        let xs = &self.xs;
        let mut ic: Vec<Matrix6<f64>> = chain.inertias.clone();
        for i in (1..n).rev() {
            let add = xs[i].transpose() * ic[i] * xs[i];
            ic[i - 1] += add;
        }
        let mut m = DMatrix::zeros(n, n);
        for i in 0..n {
            let mut f = ic[i] * chain.joints[i].subspace();
            m[(i, i)] = chain.joints[i].subspace().dot(&f);
            let mut j = i;
            while j > 0 {
                f = xs[j].transpose() * f;
                j -= 1;
                let v = f.dot(&chain.joints[j].subspace());
                m[(i, j)] = v;
                m[(j, i)] = v;
            }
        }
        m
    }
}
