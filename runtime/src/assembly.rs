//! Assembly: the elastic model of a mechanism — its DOFs, boundary conditions and the
//! global matrices assembled from the generated element kernels at each instant.
//!
//! Every node of every link carries its translations (U, V) in global axes and its slopes
//! and higher derivatives w', …, w^(k) relative to the rigid link. At a pin joint the links
//! share (U, V) and keep their own slopes (thesis Figs 20–21, eq 8.1: the matrix [Z],
//! generalised to n elements per link). Ground pins fix (U, V); pinned ends carry no moment,
//! so w'' = 0 there (Fig. 22); the crank root follows the drive mode.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::integrators::sparse::Pattern;
use crate::integrators::SparseMatrices;

use crate::kinematics::{AnyMechanism, CrankState, LinkState, Mechanism};
use crate::scene::{DriveMode, Scene};

/// The element orders the runtime can assemble (the checked-in kernels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Cubic,
    Quintic,
    Septic,
}

impl Kind {
    pub fn from_name(name: &str) -> Option<Kind> {
        match name {
            "cubic" => Some(Kind::Cubic),
            "quintic" => Some(Kind::Quintic),
            "septic" => Some(Kind::Septic),
            _ => None,
        }
    }

    /// Transverse continuity k: each node carries w', …, w^(k).
    pub fn continuity(self) -> usize {
        match self {
            Kind::Cubic => 1,
            Kind::Quintic => 2,
            Kind::Septic => 3,
        }
    }

    pub fn dofs_per_node(self) -> usize {
        self.continuity() + 2
    }

    pub fn dofs(self) -> usize {
        2 * self.dofs_per_node()
    }

    pub fn name(self) -> &'static str {
        match self {
            Kind::Cubic => "cubic",
            Kind::Quintic => "quintic",
            Kind::Septic => "septic",
        }
    }
}

/// Runs `$body` with `$k` bound to the kernel module of `$kind`.
macro_rules! with_kernels {
    ($kind:expr, $k:ident => $body:expr) => {
        match $kind {
            Kind::Cubic => {
                use ked_kernels::cubic as $k;
                $body
            }
            Kind::Quintic => {
                use ked_kernels::quintic as $k;
                $body
            }
            Kind::Septic => {
                use ked_kernels::septic as $k;
                $body
            }
        }
    };
}
pub(crate) use with_kernels;

/// Calls a function generic over const `bool`s with runtime `bool`s: one branch per
/// combination, each a separate monomorphised instance.
macro_rules! with_flags {
    ($($f:ident)::+, [$($b:expr),*], ($($arg:expr),*)) => {
        with_flags!(@ $($f)::+; []; [$($b),*]; ($($arg),*))
    };
    (@ $($f:ident)::+; [$($done:tt),*]; []; ($($arg:expr),*)) => {
        $($f)::+::<$($done),*>($($arg),*)
    };
    (@ $($f:ident)::+; [$($done:tt),*]; [$b:expr $(, $rest:expr)*]; ($($arg:expr),*)) => {
        if $b {
            with_flags!(@ $($f)::+; [$($done,)* true]; [$($rest),*]; ($($arg),*))
        } else {
            with_flags!(@ $($f)::+; [$($done,)* false]; [$($rest),*]; ($($arg),*))
        }
    };
}

/// One element: where it sits on its link and which global DOFs its local DOFs are.
#[derive(Clone, Debug)]
pub struct Element {
    pub link: usize,
    /// Distance of node 1 from the link's start node, m.
    pub start: f64,
    pub length: f64,
    /// Global DOF of each element DOF, in the kernels' order per node (U, V, w', …);
    /// `None` where a boundary condition fixes it.
    pub dofs: Vec<Option<usize>>,
    /// The free ones as (element DOF, global DOF), for scattering without branches.
    pub free: Vec<(usize, usize)>,
}

/// One link: its section, its elements, its role.
#[derive(Clone, Debug)]
pub struct Link {
    pub name: &'static str,
    pub length: f64,
    pub kind: Kind,
    /// Mass per unit length, kg/m.
    pub mass_per_length: f64,
    pub ea: f64,
    pub ei: f64,
    /// Depth in the plane of motion (strain at the surface is depth/2 · w'').
    pub depth: f64,
    pub elements: std::ops::Range<usize>,
    /// A rigid link has no elastic DOFs of its own.
    pub rigid: bool,
    /// This link's overrides of the scene's element effects.
    pub effects: LinkEffects,
}

/// Per-link overrides of [`Terms`]: `None` follows the scene's `[effects]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkEffects {
    pub rigid_body_load: Option<bool>,
    pub gyroscopic: Option<bool>,
    pub centrifugal: Option<bool>,
    pub tangential: Option<bool>,
    pub geometric_stiffness: Option<bool>,
}

impl LinkEffects {
    /// The element effects in force on this link.
    pub fn resolve(&self, terms: &Terms) -> Terms {
        Terms {
            rigid_body_load: self.rigid_body_load.unwrap_or(terms.rigid_body_load),
            gyroscopic: self.gyroscopic.unwrap_or(terms.gyroscopic),
            centrifugal: self.centrifugal.unwrap_or(terms.centrifugal),
            tangential: self.tangential.unwrap_or(terms.tangential),
            geometric_stiffness: self.geometric_stiffness.unwrap_or(terms.geometric_stiffness),
            ..*terms
        }
    }
}

/// A point mass at a joint.
#[derive(Clone, Debug)]
pub struct LumpedMass {
    pub joint: &'static str,
    pub mass: f64,
    /// Global (U, V) of the joint; `None` at ground.
    pub dofs: [Option<usize>; 2],
    /// Which link end the joint is: (link, at its end node?).
    pub link_end: (usize, bool),
}

/// The elastic model: topology, DOFs and constants; see [`Model::assemble`].
#[derive(Clone, Debug)]
pub struct Model {
    pub mechanism: AnyMechanism,
    pub links: Vec<Link>,
    pub elements: Vec<Element>,
    pub lumped: Vec<LumpedMass>,
    /// Global DOFs (before any condensation).
    pub dofs: usize,
    /// Labels of the DOFs, e.g. `A.U`, `coupler[0].w'`.
    pub labels: Vec<String>,
    /// The crank-root slope DOF, when the drive leaves it in the model.
    pub drive_dof: Option<usize>,
    /// Torsional stiffness and inertia of a compliant drive.
    pub drive_spring: Option<(f64, f64)>,
    /// Joint name → its (U, V) DOFs.
    pub joints: Vec<(&'static str, [Option<usize>; 2])>,
}

/// What to include when assembling (the scene's effects).
#[derive(Clone, Copy, Debug)]
pub struct Terms {
    pub rigid_body_load: bool,
    pub gyroscopic: bool,
    pub centrifugal: bool,
    pub tangential: bool,
    pub lumped_masses: bool,
    /// The terms in Ṫ and T̈ that make the global equations consistent with the local ones.
    pub frame_rate_terms: bool,
    /// The geometric stiffness of the axial force from the rigid-body inverse dynamics.
    pub geometric_stiffness: bool,
    pub gravity: Option<[f64; 2]>,
    pub rayleigh: (f64, f64),
}

/// Standard gravity, for weights given in force units.
pub const STANDARD_GRAVITY: f64 = 9.806_65;

impl Model {
    /// Builds the model of a validated scene.
    pub fn new(scene: &Scene, mechanism: AnyMechanism) -> Result<Model, String> {
        let names = scene.link_names();
        let link_states = mechanism
            .solve(CrankState::new(scene.drive.start_angle.0, 0.0, 0.0))
            .map_err(|e| e.to_string())?;
        let rho = scene.material.density.0;
        let e_mod = scene.material.youngs_modulus.0;
        // Joints of each link's (start, end): four-bar crank M→A, coupler A→B, rocker Q→B.
        // A rigid crank held by a rigid drive cannot move elastically at all: its far joint
        // is then fixed like a ground pin (and the crank needs no constraint rows).
        let crank_fixed = scene.links.get(names[0]).is_some_and(|l| l.rigid) && scene.drive.mode == DriveMode::Rigid;
        let a = if crank_fixed { Joint::Fixed("A") } else { Joint::Moving("A") };
        let ends: Vec<(Joint, Joint)> = match names.len() {
            3 => vec![(Joint::Ground("M"), a), (a, Joint::Moving("B")), (Joint::Ground("Q"), Joint::Moving("B"))],
            2 => vec![(Joint::Ground("M"), a), (a, Joint::Slider("slider"))],
            _ => vec![(Joint::Ground("hub"), if crank_fixed { Joint::Fixed("tip") } else { Joint::Free("tip") })],
        };
        let mut next = 0usize;
        let mut labels = Vec::new();
        let mut alloc = |label: String, labels: &mut Vec<String>| {
            labels.push(label);
            next += 1;
            next - 1
        };
        let mut joints: Vec<(&'static str, [Option<usize>; 2])> = Vec::new();
        let mut links = Vec::new();
        let mut elements = Vec::new();
        let mut drive_dof = None;
        for (j, name) in names.iter().enumerate() {
            let spec = scene.links.get(*name).cloned().unwrap_or_default();
            let kind_name = spec.element.clone().unwrap_or_else(|| scene.model.element.clone());
            let kind = Kind::from_name(&kind_name).ok_or_else(|| format!("unknown element {kind_name}"))?;
            // A rigid link moves as one body: one element carries every rigid motion.
            let n = if spec.rigid {
                1
            } else {
                spec.elements.unwrap_or(scene.model.elements_per_link)
            };
            let width = spec.width.map_or(scene.section.width.0, |q| q.0);
            let depth = spec.depth.map_or(scene.section.depth.0, |q| q.0);
            let area = width * depth;
            let inertia = width * depth.powi(3) / 12.0;
            let length = link_states[j].length;
            let k = kind.continuity();
            let first = elements.len();
            // Node DOFs along the link: (U, V) then w', …, w^(k).
            let mut node_dofs: Vec<Vec<Option<usize>>> = Vec::with_capacity(n + 1);
            for node in 0..=n {
                let at = if node == 0 {
                    Some(ends[j].0)
                } else if node == n {
                    Some(ends[j].1)
                } else {
                    None
                };
                let mut d = Vec::with_capacity(k + 2);
                match at {
                    Some(Joint::Ground(_)) => d.extend([None, None]),
                    Some(Joint::Slider(jn)) => {
                        // The slide runs along the ground line (global x): the pin moves
                        // elastically along it only.
                        let uv = match joints.iter().find(|(n, _)| *n == jn) {
                            Some((_, uv)) => *uv,
                            None => {
                                let uv = [Some(alloc(format!("{jn}.U"), &mut labels)), None];
                                joints.push((jn, uv));
                                uv
                            }
                        };
                        d.extend(uv);
                    }
                    Some(Joint::Fixed(jn)) => {
                        if !joints.iter().any(|(n, _)| *n == jn) {
                            joints.push((jn, [None, None]));
                        }
                        d.extend([None, None]);
                    }
                    Some(Joint::Moving(jn)) | Some(Joint::Free(jn)) => {
                        let uv = match joints.iter().find(|(n, _)| *n == jn) {
                            Some((_, uv)) => *uv,
                            None => {
                                let uv = [Some(alloc(format!("{jn}.U"), &mut labels)), Some(alloc(format!("{jn}.V"), &mut labels))];
                                joints.push((jn, uv));
                                uv
                            }
                        };
                        d.extend(uv);
                    }
                    None => {
                        d.push(Some(alloc(format!("{name}[{node}].U"), &mut labels)));
                        d.push(Some(alloc(format!("{name}[{node}].V"), &mut labels)));
                    }
                }
                for order in 1..=k {
                    let fixed = match at {
                        // A pin carries no moment: w'' = 0 (Fig. 22); also at a free tip.
                        _ if crank_fixed && j == 0 => true,
                        Some(Joint::Moving(_)) | Some(Joint::Free(_)) | Some(Joint::Fixed(_)) | Some(Joint::Slider(_)) => order == 2,
                        Some(Joint::Ground(_)) if j == 0 => match scene.drive.mode {
                            DriveMode::Rigid => order == 1,
                            DriveMode::Free | DriveMode::Compliant => false,
                        },
                        Some(Joint::Ground(_)) => order == 2,
                        None => false,
                    } || spec.rigid && order >= 2;
                    let label = format!("{name}[{node}].w{}", "'".repeat(order));
                    let dof = if fixed { None } else { Some(alloc(label, &mut labels)) };
                    if j == 0 && node == 0 && order == 1 {
                        drive_dof = dof;
                    }
                    d.push(dof);
                }
                node_dofs.push(d);
            }
            for e in 0..n {
                let mut dofs = node_dofs[e].clone();
                dofs.extend(node_dofs[e + 1].iter().copied());
                let free = dofs.iter().enumerate().filter_map(|(i, d)| d.map(|g| (i, g))).collect();
                elements.push(Element {
                    link: j,
                    start: length * e as f64 / n as f64,
                    length: length / n as f64,
                    dofs,
                    free,
                });
            }
            links.push(Link {
                name,
                length,
                kind,
                mass_per_length: rho * area,
                ea: e_mod * area,
                ei: e_mod * inertia,
                depth,
                elements: first..elements.len(),
                rigid: spec.rigid,
                effects: LinkEffects {
                    rigid_body_load: spec.rigid_body_load,
                    gyroscopic: spec.gyroscopic,
                    centrifugal: spec.centrifugal,
                    tangential: spec.tangential,
                    geometric_stiffness: spec.geometric_stiffness,
                },
            });
        }
        let mut lumped = Vec::new();
        for lm in &scene.lumped_masses {
            let mass = lm.mass.map(|q| q.0).or(lm.weight.map(|w| w.0 / STANDARD_GRAVITY)).unwrap_or(0.0);
            let (jn, uv) = *joints.iter().find(|(n, _)| *n == lm.joint).ok_or_else(|| format!("no joint {}", lm.joint))?;
            let link_end = ends.iter().position(|(_, b)| b.name() == jn).map(|l| (l, true)).unwrap_or((0, true));
            lumped.push(LumpedMass {
                joint: jn,
                mass,
                dofs: uv,
                link_end,
            });
        }
        let drive_spring = match scene.drive.mode {
            DriveMode::Compliant => Some((scene.drive.stiffness.map_or(0.0, |q| q.0), scene.drive.inertia.map_or(0.0, |q| q.0))),
            _ => None,
        };
        Ok(Model {
            mechanism,
            links,
            elements,
            lumped,
            dofs: next,
            labels,
            drive_dof,
            drive_spring,
            joints,
        })
    }

    /// Assembles M, C, K and f in global axes at one rigid configuration into `out`
    /// (overwritten): dense [`Assembled`] or sparse [`SparseAssembled`], the same sums in the
    /// same order either way.
    ///
    /// Each effect is its own kernel, called only when the effect is on for the element's
    /// link; a disabled effect costs nothing but its test.
    pub fn assemble(&self, states: &[LinkState], terms: &Terms, out: &mut impl Scatter) {
        out.clear();
        let axial = if self.links.iter().any(|l| l.effects.resolve(terms).geometric_stiffness) {
            let masses = crate::axial_force::link_masses(self, terms.lumped_masses);
            // The kinematics that produced `states` refuses the dead centres where the joint
            // forces are singular, so this fails only for a mechanism without inverse
            // dynamics; NaN then makes the step fail loudly instead of dropping the term.
            crate::axial_force::axial_forces(self, states, &masses, terms.gravity.unwrap_or([0.0, 0.0]))
                .unwrap_or_else(|_| vec![[f64::NAN; 3]; self.links.len()])
        } else {
            Vec::new()
        };
        for (index, el) in self.elements.iter().enumerate() {
            let link = &self.links[el.link];
            let terms = &link.effects.resolve(terms);
            let st = &states[el.link];
            let (s, c) = st.angle.sin_cos();
            let (l, m, ea, ei) = (el.length, link.mass_per_length, link.ea, link.ei);
            let (w, alpha) = (st.omega, st.alpha);
            // Node-1 acceleration resolved in the element frame (the kernels' ax1, ay1).
            let acc = st.point(el.start).acc;
            let (ax1, ay1) = (acc[0] * c + acc[1] * s, -acc[0] * s + acc[1] * c);
            // One fused kernel per element, monomorphised for the enabled rotation effects:
            // a disabled effect's terms are not computed at all.
            with_kernels!(link.kind, kern => {
                let (mass, mut damp, mut stiff, elastic, load) = with_flags!(
                    kern::global_blocks,
                    [terms.gyroscopic && w != 0.0, terms.centrifugal && w != 0.0, terms.tangential && alpha != 0.0, terms.frame_rate_terms && (w != 0.0 || alpha != 0.0)],
                    (l, m, ea, ei, w, alpha, ax1, ay1, c, s)
                );
                let (ra, rb) = terms.rayleigh;
                if ra != 0.0 {
                    add_scaled(&mut damp, &mass, ra);
                }
                if rb != 0.0 {
                    add_scaled(&mut damp, &elastic, rb);
                }
                if terms.geometric_stiffness {
                    let [p0, p1, p2] = crate::axial_force::shifted(&axial[el.link], el.start);
                    add_scaled(&mut stiff, &kern::geometric_stiffness_global(l, p0, p1, p2, c, s), 1.0);
                }
                out.add_element(index, &el.free, [&mass, &damp, &stiff]);
                if terms.rigid_body_load {
                    scatter_vec(out.force(), &el.free, &load);
                }
                if let Some([gx, gy]) = terms.gravity {
                    scatter_vec(out.force(), &el.free, &kern::gravity_load_global(l, m, gx, gy, c, s));
                }
            });
        }
        if terms.lumped_masses {
            for lm in &self.lumped {
                let (link, _) = lm.link_end;
                let st = &states[link];
                let acc = st.point(st.length).acc;
                for (axis, dof) in lm.dofs.iter().enumerate() {
                    if let Some(d) = *dof {
                        out.add_diagonal(Part::Mass, d, lm.mass);
                        if terms.rayleigh.0 != 0.0 {
                            out.add_diagonal(Part::Damping, d, terms.rayleigh.0 * lm.mass);
                        }
                        if terms.rigid_body_load {
                            out.force()[d] -= lm.mass * acc[axis];
                        }
                        if let Some(g) = terms.gravity {
                            out.force()[d] += lm.mass * g[axis];
                        }
                    }
                }
            }
        }
        if let (Some(d), Some((k, j))) = (self.drive_dof, self.drive_spring) {
            out.add_diagonal(Part::Stiffness, d, k);
            out.add_diagonal(Part::Mass, d, j);
        }
    }

    /// The sparsity pattern of the assembled matrices (every element couples its free DOFs)
    /// and where each element's blocks go in it, for [`SparseAssembled`].
    pub fn sparse_layout(&self) -> Result<SparseLayout, String> {
        let blocks: Vec<Vec<usize>> = self.elements.iter().map(|el| el.free.iter().map(|&(_, g)| g).collect()).collect();
        let (pattern, positions) = Pattern::from_blocks(self.dofs, &blocks)?;
        Ok(SparseLayout { pattern, positions })
    }

    /// The global DOF values of one element (zeros where fixed), in kernel order.
    pub fn element_vector(&self, el: &Element, x: &[f64], out: &mut [f64]) {
        for (o, d) in out.iter_mut().zip(&el.dofs) {
            *o = d.map_or(0.0, |d| x[d]);
        }
    }

    /// Bending (surface, (depth/2)·w'') and axial (u') strain at distance `xi` along link
    /// `link`, from the global DOF vector `x`.
    pub fn strain(&self, link: usize, xi: f64, states: &[LinkState], x: &[f64]) -> (f64, f64) {
        let lk = &self.links[link];
        let els = &self.elements[lk.elements.clone()];
        // The element containing xi (the last one for xi = L); at an interior node the
        // curvature of C¹ elements jumps, so average the two sides there.
        let mut sum = (0.0, 0.0);
        let mut count = 0.0;
        for el in els {
            let local = xi - el.start;
            let tol = 1e-9 * el.length;
            if local < -tol || local > el.length + tol {
                continue;
            }
            let (s, c) = states[link].angle.sin_cos();
            let mut g = [0.0; 10];
            self.element_vector(el, x, &mut g[..lk.kind.dofs()]);
            let local_dofs = to_local(&g[..lk.kind.dofs()], lk.kind.dofs_per_node(), c, s);
            let xl = local.clamp(0.0, el.length);
            let (wxx, ux) = with_kernels!(lk.kind, kern => {
                let nxx = kern::shape_w_xx(el.length, xl);
                let nx = kern::shape_u_x(el.length, xl);
                (dot(&nxx, &local_dofs), dot(&nx, &local_dofs))
            });
            sum.0 += 0.5 * lk.depth * wxx;
            sum.1 += ux;
            count += 1.0;
        }
        (sum.0 / count, sum.1 / count)
    }

    /// Transverse deflection w at distance `xi` along a link (for the small-deformation check).
    pub fn deflection(&self, link: usize, xi: f64, states: &[LinkState], x: &[f64]) -> f64 {
        let lk = &self.links[link];
        for el in &self.elements[lk.elements.clone()] {
            let local = xi - el.start;
            if local < -1e-9 * el.length || local > el.length * (1.0 + 1e-9) {
                continue;
            }
            let (s, c) = states[link].angle.sin_cos();
            let mut g = [0.0; 10];
            self.element_vector(el, x, &mut g[..lk.kind.dofs()]);
            let local_dofs = to_local(&g[..lk.kind.dofs()], lk.kind.dofs_per_node(), c, s);
            let xl = local.clamp(0.0, el.length);
            return with_kernels!(lk.kind, kern => dot(&kern::shape_w(el.length, xl), &local_dofs));
        }
        0.0
    }
}

#[derive(Clone, Copy, Debug)]
enum Joint {
    Ground(&'static str),
    /// A moving joint whose elastic translations are held at zero.
    Fixed(&'static str),
    /// A pin on a slider that runs along the global x axis.
    Slider(&'static str),
    Moving(&'static str),
    Free(&'static str),
}

impl Joint {
    fn name(self) -> &'static str {
        match self {
            Joint::Ground(n) | Joint::Fixed(n) | Joint::Slider(n) | Joint::Moving(n) | Joint::Free(n) => n,
        }
    }
}

/// Which of the assembled matrices.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    Mass,
    Damping,
    Stiffness,
}

/// Where [`Model::assemble`] adds what it assembles.
pub trait Scatter {
    /// Sets every matrix and the force to zero.
    fn clear(&mut self);
    /// Adds element `element`'s blocks of M, C and K at its free DOFs.
    fn add_element<const N: usize>(&mut self, element: usize, free: &[(usize, usize)], blocks: [&[[f64; N]; N]; 3]);
    /// Adds `value` at (dof, dof) of one matrix.
    fn add_diagonal(&mut self, part: Part, dof: usize, value: f64);
    fn force(&mut self) -> &mut DVector<f64>;
}

impl Scatter for Assembled {
    fn clear(&mut self) {
        Assembled::clear(self);
    }
    fn add_element<const N: usize>(&mut self, _element: usize, free: &[(usize, usize)], [m, c, k]: [&[[f64; N]; N]; 3]) {
        scatter(&mut self.mass, free, m);
        scatter(&mut self.damping, free, c);
        scatter(&mut self.stiffness, free, k);
    }
    fn add_diagonal(&mut self, part: Part, dof: usize, value: f64) {
        let m = match part {
            Part::Mass => &mut self.mass,
            Part::Damping => &mut self.damping,
            Part::Stiffness => &mut self.stiffness,
        };
        m[(dof, dof)] += value;
    }
    fn force(&mut self) -> &mut DVector<f64> {
        &mut self.force
    }
}

/// The sparsity pattern of a model's matrices and, per element, the value position of each
/// entry of its blocks (column-major over its free DOFs), from [`Model::sparse_layout`].
#[derive(Clone, Debug)]
pub struct SparseLayout {
    pub pattern: Arc<Pattern>,
    pub positions: Vec<Vec<usize>>,
}

/// Sparse matrices being assembled: M, C, K on a model's [`SparseLayout`] and f.
pub struct SparseAssembled<'a> {
    pub layout: &'a SparseLayout,
    pub matrices: &'a mut SparseMatrices,
    pub force: &'a mut DVector<f64>,
}

impl Scatter for SparseAssembled<'_> {
    fn clear(&mut self) {
        for m in [&mut self.matrices.mass, &mut self.matrices.damping, &mut self.matrices.stiffness] {
            m.values.fill(0.0);
        }
        self.force.fill(0.0);
    }
    fn add_element<const N: usize>(&mut self, element: usize, free: &[(usize, usize)], [m, c, k]: [&[[f64; N]; N]; 3]) {
        let positions = &self.layout.positions[element];
        let SparseMatrices { mass, damping, stiffness } = &mut *self.matrices;
        // The order of the dense scatter: column by column, so every entry is the same sum.
        let mut p = positions.iter();
        for &(j, _) in free {
            for &(i, _) in free {
                let at = *p.next().expect("a position per entry");
                mass.values[at] += m[i][j];
                damping.values[at] += c[i][j];
                stiffness.values[at] += k[i][j];
            }
        }
    }
    fn add_diagonal(&mut self, part: Part, dof: usize, value: f64) {
        let m = match part {
            Part::Mass => &mut self.matrices.mass,
            Part::Damping => &mut self.matrices.damping,
            Part::Stiffness => &mut self.matrices.stiffness,
        };
        let at = m.pattern.diagonal(dof);
        m.values[at] += value;
    }
    fn force(&mut self) -> &mut DVector<f64> {
        self.force
    }
}

/// Dense assembled matrices, reused between calls.
#[derive(Clone, Debug)]
pub struct Assembled {
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
    pub force: DVector<f64>,
}

impl Assembled {
    pub fn new(n: usize) -> Self {
        Assembled {
            mass: DMatrix::zeros(n, n),
            damping: DMatrix::zeros(n, n),
            stiffness: DMatrix::zeros(n, n),
            force: DVector::zeros(n),
        }
    }

    fn clear(&mut self) {
        self.mass.fill(0.0);
        self.damping.fill(0.0);
        self.stiffness.fill(0.0);
        self.force.fill(0.0);
    }
}

/// Adds an element block into a global (column-major) matrix at its free DOFs.
fn scatter<const N: usize>(out: &mut DMatrix<f64>, free: &[(usize, usize)], block: &[[f64; N]; N]) {
    let n = out.nrows();
    let data = out.as_mut_slice();
    for &(j, gj) in free {
        let col = &mut data[gj * n..(gj + 1) * n];
        for &(i, gi) in free {
            col[gi] += block[i][j];
        }
    }
}

fn scatter_vec<const N: usize>(out: &mut DVector<f64>, free: &[(usize, usize)], v: &[f64; N]) {
    for &(i, gi) in free {
        out[gi] += v[i];
    }
}

fn add_scaled<const N: usize>(a: &mut [[f64; N]; N], b: &[[f64; N]; N], k: f64) {
    for (ra, rb) in a.iter_mut().zip(b) {
        for (x, y) in ra.iter_mut().zip(rb) {
            *x += k * y;
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Global (U, V, w', …) per node to local (u, w, w', …): s = Tᵀ S.
pub(crate) fn to_local(g: &[f64], per_node: usize, c: f64, s: f64) -> [f64; 10] {
    let mut out = [0.0; 10];
    out[..g.len()].copy_from_slice(g);
    for node in 0..2 {
        let (iu, iw) = (node * per_node, node * per_node + 1);
        let (u, v) = (g[iu], g[iw]);
        out[iu] = c * u + s * v;
        out[iw] = -s * u + c * v;
    }
    out
}
