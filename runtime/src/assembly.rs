//! Assembly: the elastic model of a mechanism — its DOFs, boundary conditions and the
//! global matrices assembled from the generated element kernels at each instant.
//!
//! Every node of every link carries its translations (U, V) in global axes and its slopes
//! and higher derivatives w', …, w^(k) relative to the rigid link. At a pin joint the links
//! share (U, V) and keep their own slopes (thesis Figs 20–21, eq 8.1: the matrix \[Z],
//! generalised to n elements per link). Ground pins fix (U, V); pinned ends carry no moment,
//! so w'' = 0 there (Fig. 22); the crank root follows the drive mode.
//!
//! The model is built from the mechanism's topology ([`crate::topology::Linkage`], see
//! [`Model::from_linkage`]): which link ends share a node, which are grounded, guided or
//! driven, where the lumped masses sit — never from which of the shorthand mechanisms it is.

use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use crate::integrators::sparse::Pattern;
use crate::integrators::SparseMatrices;
use crate::inverse_dynamics::LinkMass;
use crate::kinematics::{AnyMechanism, CrankState, LinkState, Mechanism};
use crate::scene::{DriveMode, Scene};
use crate::topology::{Body, JointKind, LinkKind, Linkage, MassAt, Vec2};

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
    /// Its root slope is held by a rigid drive from the ground.
    pub clamped_root: bool,
    /// One of its ends is joined to nothing (a driven link's tip).
    pub free_end: bool,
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
    /// The beam end it moves with: (beam, ξ = 0 or its length); the rigid-body load takes
    /// that point's acceleration, the inverse dynamics puts the mass there.
    pub at: (usize, f64),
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
    /// Moving joint (node group) name → its (U, V) DOFs.
    pub joints: Vec<(&'static str, [Option<usize>; 2])>,
    /// Per entry of `joints`: the beam end its rigid position is read from, (beam, ξ).
    pub joint_at: Vec<(usize, f64)>,
    /// Sliders on a ground guide that does not run along an axis: n · (U, V) = 0 for the
    /// (U, V) DOFs of the slider's node group and the guide's normal n (a constraint row).
    pub guides: Vec<([usize; 2], [f64; 2])>,
}

/// What the topology leaves to the scene's `[model]` and `[drive]` tables.
#[derive(Clone, Debug)]
pub struct ModelOptions {
    /// The element of a beam that does not name one.
    pub element: String,
    pub elements_per_link: usize,
    pub drive_mode: DriveMode,
    /// Torsional stiffness and inertia of a compliant drive.
    pub drive_spring: Option<(f64, f64)>,
}

/// A `&'static str` for a name the model shows (labels, CSV columns): the names of links and
/// joints come from the scene, and one copy of each is kept for the life of the program.
fn intern(name: &str) -> &'static str {
    static NAMES: std::sync::Mutex<Vec<&'static str>> = std::sync::Mutex::new(Vec::new());
    let mut names = NAMES.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(n) = names.iter().find(|n| **n == name) {
        return n;
    }
    let n: &'static str = Box::leak(name.to_string().into_boxed_str());
    names.push(n);
    n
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
    /// Builds the model of a validated scene: its shorthand (`fourbar`, `slider-crank`,
    /// `driven-link`) expands into the general topology ([`crate::topology::shorthand::expand`])
    /// and the model is built from that, by [`Model::from_linkage`]; `mechanism` is the
    /// scene's closed-form kinematics, which gives the link states at every instant.
    pub fn new(scene: &Scene, mechanism: AnyMechanism) -> Result<Model, String> {
        let linkage = crate::topology::shorthand::expand(scene)?;
        let options = ModelOptions {
            element: scene.model.element.clone(),
            elements_per_link: scene.model.elements_per_link,
            drive_mode: scene.drive.mode,
            drive_spring: match scene.drive.mode {
                DriveMode::Compliant => Some((scene.drive.stiffness.map_or(0.0, |q| q.0), scene.drive.inertia.map_or(0.0, |q| q.0))),
                _ => None,
            },
        };
        Model::from_linkage(&linkage, &options, mechanism)
    }

    /// Builds the elastic model of a linkage from its topology alone (issue 12 item 4).
    ///
    /// - Every beam is a chain of elements; each node carries (U, V) and w', …, w^(k).
    /// - **Pins share translations**: the link ends that a revolute joint joins (directly, or
    ///   through a block pinned at one point) are one node group with one (U, V); a group that
    ///   reaches the ground has none. Slopes stay each link's own, and an end at a pin carries
    ///   no moment (w'' = 0, Fig. 22).
    /// - **Sliders constrain the normal displacement**: a prismatic joint on a ground guide at
    ///   angle α holds −U sin α + V cos α = 0 for its group (U or V itself is left out when the
    ///   guide runs along an axis; otherwise a constraint row, see [`Model::guides`]).
    /// - **Drives**: the root slope of a link driven from the ground is held (rigid), free, or
    ///   on a torsional spring and flywheel (compliant); a rigid beam rigidly driven from a
    ///   ground pin cannot move elastically at all, and fixes every node group it touches.
    /// - **Rigid links** keep one element and get their rigid-body conditions in
    ///   `constraints`.
    /// - **Lumped masses** sit on the link [`Linkage::mass_carrier`] names (a block's own mass
    ///   on its point), moved to the beam end of their node group ([`Model::lumped`]).
    ///
    /// `mechanism` gives the link states of the beams, in the linkage's order of beams; the
    /// lengths must agree with the topology's.
    ///
    /// A joint between a beam's ends, on its axis (a ternary beam), must fall on a node of the
    /// beam's uniform mesh. Not yet in the elastic model (refused with the link or joint
    /// named): joints off a beam's axis (brackets), blocks joined at more than one point,
    /// prismatic joints on a moving guide and drives relative to a moving link.
    pub fn from_linkage(linkage: &Linkage, options: &ModelOptions, mechanism: AnyMechanism) -> Result<Model, String> {
        let start_crank = match linkage.drives.first().map(|d| d.law.at(0.0)) {
            Some(Some([a, _, _])) => a,
            _ => return Err("the linkage has no drive that starts at t = 0".into()),
        };
        let link_states = mechanism.solve(CrankState::new(start_crank, 0.0, 0.0)).map_err(|e| e.to_string())?;
        let lengths: Vec<f64> = link_states.iter().map(|s| s.length).collect();
        let l = Layout::new(linkage, options, Some(&lengths))?;
        Ok(Model {
            mechanism,
            links: l.links,
            elements: l.elements,
            lumped: l.lumped,
            dofs: l.dofs,
            labels: l.labels,
            drive_dof: l.drive_dof,
            drive_spring: l.drive_spring,
            joints: l.joints,
            joint_at: l.joint_at,
            guides: l.guides,
        })
    }
}

/// The elastic layout of a linkage — links, elements, DOFs, lumped masses, joints — from its
/// topology alone: everything of a [`Model`] but the kinematics that moves it. See
/// [`Model::from_linkage`].
#[derive(Clone, Debug)]
pub struct Layout {
    pub links: Vec<Link>,
    pub elements: Vec<Element>,
    pub lumped: Vec<LumpedMass>,
    pub dofs: usize,
    pub labels: Vec<String>,
    pub drive_dof: Option<usize>,
    pub drive_spring: Option<(f64, f64)>,
    pub joints: Vec<(&'static str, [Option<usize>; 2])>,
    pub joint_at: Vec<(usize, f64)>,
    pub guides: Vec<([usize; 2], [f64; 2])>,
}

impl Layout {
    /// The layout of `linkage`; `lengths`, when given, are the beams' lengths as the
    /// kinematics has them (checked against the topology's, and used).
    pub fn new(linkage: &Linkage, options: &ModelOptions, lengths: Option<&[f64]>) -> Result<Layout, String> {
        let beams: Vec<usize> = (0..linkage.links.len()).filter(|&i| linkage.links[i].beam().is_some()).collect();
        if let Some(l) = lengths.filter(|l| l.len() != beams.len()) {
            return Err(format!(
                "the kinematics gives {} link states for the {} beams of the linkage",
                l.len(),
                beams.len()
            ));
        }
        let scale = linkage.length_scale();
        let same = |p: Vec2, q: Vec2| (p[0] - q[0]).hypot(p[1] - q[1]) <= 1e-9 * scale;
        // Sites: every beam's ends, every joint's sides; pins unite them into node groups.
        let mut sites: Vec<(Body, Vec2)> = Vec::new();
        let site_of =
            |body: Body, at: Vec2, sites: &mut Vec<(Body, Vec2)>| match sites.iter().position(|(b, p)| *b == body && (body == Body::Ground || same(*p, at))) {
                Some(i) => i,
                None => {
                    sites.push((body, at));
                    sites.len() - 1
                }
            };
        let mut beam_ends = Vec::new();
        for &i in &beams {
            let (length, _) = linkage.links[i].beam().expect("a beam");
            beam_ends.push([
                site_of(Body::Link(i), [0.0, 0.0], &mut sites),
                site_of(Body::Link(i), [length, 0.0], &mut sites),
            ]);
        }
        // Elements along a beam: a rigid link moves as one body, one element carries every
        // rigid motion.
        let elements_of = |i: usize| match &linkage.links[i].kind {
            LinkKind::Beam { flexible: false, .. } | LinkKind::Block { .. } => 1,
            LinkKind::Beam { elements, .. } => elements.unwrap_or(options.elements_per_link),
        };
        let mut joint_sites = Vec::new();
        for j in &linkage.joints {
            for side in [&j.a, &j.b] {
                if let Body::Link(i) = side.body {
                    let link = &linkage.links[i];
                    match link.beam() {
                        Some((length, _)) if !(same(side.point, [0.0, 0.0]) || same(side.point, [length, 0.0])) => {
                            // A joint between the ends, on the axis, sits on a node of the beam's
                            // uniform mesh; off the axis (a bracket) it is not yet modelled.
                            let n = elements_of(i) as f64;
                            let node = (side.point[0] / length * n).round();
                            if side.point[1].abs() > 1e-9 * scale || !same(side.point, [length * node / n, 0.0]) || node <= 0.0 || node >= n {
                                return Err(format!(
                                    "joint '{}': '{}' of link '{}' is neither an end nor a node of its {} elements on its axis \
                                     (brackets off the axis and joints between nodes are not yet in the elastic model)",
                                    j.name, side.label, link.name, n
                                ));
                            }
                        }
                        None if !same(side.point, [0.0, 0.0]) => {
                            return Err(format!(
                                "joint '{}': the elastic model joins a block at its centre only ('{}')",
                                j.name, side.label
                            ))
                        }
                        _ => {}
                    }
                }
            }
            joint_sites.push([site_of(j.a.body, j.a.point, &mut sites), site_of(j.b.body, j.b.point, &mut sites)]);
        }
        // Union-find of the sites over the pins.
        let mut parent: Vec<usize> = (0..sites.len()).collect();
        fn root(parent: &mut [usize], mut i: usize) -> usize {
            while parent[i] != i {
                parent[i] = parent[parent[i]];
                i = parent[i];
            }
            i
        }
        for (j, s) in linkage.joints.iter().zip(&joint_sites) {
            if j.kind == JointKind::Revolute {
                let (a, b) = (root(&mut parent, s[0]), root(&mut parent, s[1]));
                parent[a.max(b)] = a.min(b);
            }
        }
        let group: Vec<usize> = (0..sites.len()).map(|i| root(&mut parent, i)).collect();
        let grounded = |g: usize| sites.iter().enumerate().any(|(i, (b, _))| group[i] == g && *b == Body::Ground);
        // A rigid beam rigidly driven from a ground pin is elastically fixed, and so is every
        // group it touches.
        let ground_driven = |i: usize| linkage.drives.iter().position(|d| d.link == i && d.relative_to == Body::Ground);
        for d in &linkage.drives {
            if d.relative_to != Body::Ground {
                return Err(format!("drive '{}': drives relative to a moving link are not yet in the elastic model", d.name));
            }
        }
        let fixed_beam: Vec<bool> = beams
            .iter()
            .enumerate()
            .map(|(b, &i)| {
                let rigid = matches!(linkage.links[i].kind, LinkKind::Beam { flexible: false, .. });
                rigid && options.drive_mode == DriveMode::Rigid && ground_driven(i).is_some() && beam_ends[b].iter().any(|&s| grounded(group[s]))
            })
            .collect();
        let fixed_group = |g: usize| grounded(g) || beam_ends.iter().zip(&fixed_beam).any(|(ends, &f)| f && ends.iter().any(|&s| group[s] == g));
        // Prismatic joints: the normal of a ground guide for the slider's group.
        let mut normals: Vec<(usize, Vec2)> = Vec::new();
        for (j, s) in linkage.joints.iter().zip(&joint_sites) {
            if let JointKind::Prismatic { angle } = j.kind {
                if j.a.body != Body::Ground {
                    return Err(format!("joint '{}': a slider on a moving guide is not yet in the elastic model", j.name));
                }
                normals.push((group[s[1]], [-angle.sin(), angle.cos()]));
            }
        }
        // A group's name: its first revolute joint's, else the site's `link.point`.
        let group_name = |g: usize| -> &'static str {
            for (j, s) in linkage.joints.iter().zip(&joint_sites) {
                if j.kind == JointKind::Revolute && group[s[0]] == g {
                    return intern(&j.name);
                }
            }
            match sites[g].0 {
                Body::Link(i) => intern(&format!("{}.{}", linkage.links[i].name, if sites[g].1[0] == 0.0 { "start" } else { "end" })),
                Body::Ground => "ground",
            }
        };
        let mut next = 0usize;
        let mut labels = Vec::new();
        let mut alloc = |label: String, labels: &mut Vec<String>| {
            labels.push(label);
            next += 1;
            next - 1
        };
        let mut group_dofs: Vec<Option<[Option<usize>; 2]>> = vec![None; sites.len()];
        let mut joints: Vec<(&'static str, [Option<usize>; 2])> = Vec::new();
        let mut joint_at: Vec<(usize, f64)> = Vec::new();
        let mut guides = Vec::new();
        let mut links = Vec::new();
        let mut elements = Vec::new();
        let mut drive_dof = None;
        for (j, &li) in beams.iter().enumerate() {
            let topo = &linkage.links[li];
            let LinkKind::Beam {
                length,
                section,
                flexible,
                elements: _,
                element,
                effects,
            } = &topo.kind
            else {
                unreachable!("beams are beams")
            };
            let name = intern(&topo.name);
            let rigid = !flexible;
            let kind_name = element.clone().unwrap_or_else(|| options.element.clone());
            let kind = Kind::from_name(&kind_name).ok_or_else(|| format!("link '{name}': unknown element {kind_name}"))?;
            let n = elements_of(li);
            let topology_length = *length;
            let length = lengths.map_or(topology_length, |l| l[j]);
            if (length - topology_length).abs() > 1e-9 * scale {
                return Err(format!(
                    "link '{name}': the kinematics' length {length} m differs from the topology's {topology_length} m"
                ));
            }
            let k = kind.continuity();
            let first = elements.len();
            let driven = ground_driven(li).map(|d| d == 0);
            // Node DOFs along the link: (U, V) then w', …, w^(k).
            let mut node_dofs: Vec<Vec<Option<usize>>> = Vec::with_capacity(n + 1);
            let mut free_end = false;
            let mut clamped_root = false;
            for node in 0..=n {
                let is_end = node == 0 || node == n;
                let site = match node {
                    0 => Some(beam_ends[j][0]),
                    _ if node == n => Some(beam_ends[j][1]),
                    // A joint on an interior node (a ternary beam).
                    _ => sites
                        .iter()
                        .position(|(b, p)| *b == Body::Link(li) && same(*p, [topology_length * node as f64 / n as f64, 0.0])),
                };
                let mut d = Vec::with_capacity(k + 2);
                let g = site.map(|s| group[s]);
                let at_ground = g.is_some_and(grounded);
                match g {
                    Some(g) => {
                        let uv = match group_dofs[g] {
                            Some(uv) => uv,
                            None => {
                                let gname = group_name(g);
                                let uv = if fixed_group(g) {
                                    [None, None]
                                } else {
                                    let mut uv = [None, None];
                                    let normal = normals.iter().find(|(ng, _)| *ng == g).map(|(_, n)| *n);
                                    // A guide along an axis leaves out the normal DOF itself.
                                    let keep = match normal {
                                        Some([nx, _]) if nx.abs() < 1e-15 => [true, false],
                                        Some([_, ny]) if ny.abs() < 1e-15 => [false, true],
                                        _ => [true, true],
                                    };
                                    for (axis, label) in ["U", "V"].iter().enumerate() {
                                        if keep[axis] {
                                            uv[axis] = Some(alloc(format!("{gname}.{label}"), &mut labels));
                                        }
                                    }
                                    if let (Some(nrm), [Some(u), Some(v)]) = (normal, uv) {
                                        guides.push(([u, v], nrm));
                                    }
                                    uv
                                };
                                group_dofs[g] = Some(uv);
                                if !at_ground {
                                    joints.push((gname, uv));
                                    joint_at.push((j, length * node as f64 / n as f64));
                                }
                                uv
                            }
                        };
                        if !at_ground {
                            // The joint's position is read off the last beam that reaches it.
                            if let Some(p) = joints.iter().position(|(jn, _)| *jn == group_name(g)) {
                                joint_at[p] = (j, length * node as f64 / n as f64);
                            }
                        }
                        free_end |= is_end && !joint_sites.iter().flatten().any(|&s| group[s] == g);
                        d.extend(uv);
                    }
                    None => {
                        d.push(Some(alloc(format!("{name}[{node}].U"), &mut labels)));
                        d.push(Some(alloc(format!("{name}[{node}].V"), &mut labels)));
                    }
                }
                for order in 1..=k {
                    let fixed = match g {
                        _ if fixed_beam[j] => true,
                        Some(_) if at_ground && driven.is_some() => match options.drive_mode {
                            DriveMode::Rigid => order == 1,
                            DriveMode::Free | DriveMode::Compliant => false,
                        },
                        // A pin carries no moment: w'' = 0 (Fig. 22); also at a free end.
                        Some(_) if is_end => order == 2,
                        // A pin between the ends loads the beam with a force, not a moment.
                        Some(_) => false,
                        None => false,
                    } || rigid && order >= 2;
                    if at_ground && driven.is_some() && order == 1 {
                        clamped_root = options.drive_mode == DriveMode::Rigid;
                    }
                    let label = format!("{name}[{node}].w{}", "'".repeat(order));
                    let dof = if fixed { None } else { Some(alloc(label, &mut labels)) };
                    if at_ground && driven == Some(true) && order == 1 {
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
            let (width, depth) = (section.width, section.depth);
            let (area, inertia) = (width * depth, width * depth.powi(3) / 12.0);
            links.push(Link {
                name,
                length,
                kind,
                mass_per_length: section.density * area,
                ea: section.youngs_modulus * area,
                ei: section.youngs_modulus * inertia,
                depth,
                elements: first..elements.len(),
                rigid,
                effects: LinkEffects {
                    rigid_body_load: effects.rigid_body_load,
                    gyroscopic: effects.gyroscopic,
                    centrifugal: effects.centrifugal,
                    tangential: effects.tangential,
                    geometric_stiffness: effects.geometric_stiffness,
                },
                clamped_root,
                free_end,
            });
        }
        // Lumped masses: on the carrier's point, then on the beam end of that node group (the
        // beam furthest from the ground, of equals the later: the carrier itself if a beam).
        let dist = linkage.ground_distances();
        let beam_at = |site: usize| -> Option<(usize, f64)> {
            let g = group[site];
            let mut best: Option<(usize, usize)> = None;
            'search: for (b, ends) in beam_ends.iter().enumerate() {
                for (end, &s) in ends.iter().enumerate() {
                    if s == site {
                        best = Some((b, end));
                        break 'search;
                    }
                    if group[s] == g && best.is_none_or(|(bb, _)| dist[beams[b]] >= dist[beams[bb]]) {
                        best = Some((b, end));
                    }
                }
            }
            best.map(|(b, end)| (b, if end == 0 { 0.0 } else { links[b].length }))
        };
        let mut lumped = Vec::new();
        let mut place = |mass: f64, body: Body, at: Vec2, what: &str| -> Result<(), String> {
            let site = sites
                .iter()
                .position(|(b, p)| *b == body && same(*p, at))
                .ok_or_else(|| format!("{what}: the elastic model takes point masses at joints and beam ends only"))?;
            let (beam, xi) = beam_at(site).ok_or_else(|| format!("{what}: no beam end at its point"))?;
            let g = group[site];
            lumped.push(LumpedMass {
                joint: group_name(g),
                mass,
                dofs: group_dofs[g].unwrap_or([None, None]),
                at: (beam, xi),
            });
            Ok(())
        };
        for m in &linkage.masses {
            let carrier = linkage.mass_carrier(m);
            let point = match m.at {
                MassAt::Point { point, .. } => point,
                MassAt::Joint(ji) => {
                    let jt = &linkage.joints[ji];
                    if jt.a.body == Body::Link(carrier) {
                        jt.a.point
                    } else {
                        jt.b.point
                    }
                }
            };
            place(
                m.mass,
                Body::Link(carrier),
                point,
                &format!("the mass on link '{}'", linkage.links[carrier].name),
            )?;
        }
        for (i, l) in linkage.links.iter().enumerate() {
            if let LinkKind::Block { mass, .. } = l.kind {
                if mass != 0.0 {
                    place(mass, Body::Link(i), [0.0, 0.0], &format!("block '{}'", l.name))?;
                }
            }
        }
        Ok(Layout {
            links,
            elements,
            lumped,
            dofs: next,
            labels,
            drive_dof,
            drive_spring: options.drive_spring,
            joints,
            joint_at,
            guides,
        })
    }
}

impl Model {
    /// The rigid-body masses of the beams for the inverse dynamics: μ from the section, and
    /// the lumped masses (when `lumped`) at the beam ends [`Model::lumped`] puts them on —
    /// the one rule, [`Linkage::mass_carrier`], applied once in [`Model::from_linkage`].
    pub fn beam_masses(&self, lumped: bool) -> Vec<LinkMass> {
        let mut masses: Vec<LinkMass> = self.links.iter().map(|l| LinkMass::uniform(l.mass_per_length)).collect();
        if lumped {
            for lm in &self.lumped {
                let (beam, xi) = lm.at;
                if xi == 0.0 {
                    masses[beam].start_mass += lm.mass;
                } else {
                    masses[beam].end_mass += lm.mass;
                }
            }
        }
        masses
    }

    /// The rigid position of the moving joint `k` of [`Model::joints`].
    pub fn joint_position(&self, states: &[LinkState], k: usize) -> [f64; 2] {
        let (beam, xi) = self.joint_at[k];
        states[beam].point(xi).pos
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
            let masses = self.beam_masses(terms.lumped_masses);
            // The kinematics that produced `states` refuses the dead centres where the joint
            // forces are singular, so this fails only for a mechanism without inverse
            // dynamics; NaN then makes the step fail loudly instead of dropping the term.
            crate::axial_force::axial_forces(&self.mechanism, states, &masses, terms.gravity.unwrap_or([0.0, 0.0]))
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
                let (link, xi) = lm.at;
                let acc = states[link].point(xi).acc;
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

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> ModelOptions {
        ModelOptions {
            element: "quintic".into(),
            elements_per_link: 1,
            drive_mode: DriveMode::Rigid,
            drive_spring: None,
        }
    }

    fn layout(text: &str, file: &str) -> Result<Layout, String> {
        let linkage = crate::topology::scene::parse(text, file).map_err(|e| e.to_string())?;
        Layout::new(&linkage, &options(), None)
    }

    /// The five-bar of `scenes/linkages/`: two rigid cranks rigidly driven from the ground fix
    /// their pins A and B; the couplers (4 quintic elements each) share P's translations.
    /// Count by hand: left coupler w' at A, 3 interior nodes of (U, V, w', w''), P's (U, V) and
    /// w' (w'' = 0 at a pin): 1 + 12 + 3; the right coupler the same without P's (U, V): 14.
    #[test]
    fn the_five_bar_layout_shares_the_coupler_pin_and_fixes_the_crank_pins() {
        let l = layout(include_str!("../scenes/linkages/five-bar-two-drives.toml"), "five-bar").unwrap();
        assert_eq!(l.dofs, 30, "{:?}", l.labels);
        let names: Vec<_> = l.joints.iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["A", "B", "P"]);
        assert_eq!(l.joints[0].1, [None, None]);
        assert_eq!(l.joints[1].1, [None, None]);
        let p = l.joints[2].1;
        assert!(p[0].is_some() && p[1].is_some());
        // Both couplers' end nodes carry P's DOFs.
        let ends: Vec<_> = [2, 3].iter().map(|&b| l.elements[l.links[b].elements.end - 1].dofs[4..6].to_vec()).collect();
        assert_eq!(ends[0], p.to_vec());
        assert_eq!(ends[1], p.to_vec());
        // The 50 g at P rides on the left coupler (`on`), at its end.
        assert_eq!(l.lumped.len(), 1);
        assert_eq!((l.lumped[0].joint, l.lumped[0].at.0, l.lumped[0].dofs), ("P", 2, p));
        assert!((l.lumped[0].at.1 - 0.2).abs() < 1e-15);
        assert!((l.lumped[0].mass - 0.05).abs() < 1e-15);
        assert_eq!(l.drive_dof, None, "the driven cranks are rigid and held");
        assert!(l.guides.is_empty());
    }

    /// The offset slider-crank of `scenes/linkages/` gives the layout of the `slider-crank`
    /// shorthand with the same data: the same DOFs (crank root w'', an interior node, A's
    /// (U, V) and w'; the rigid rod's slopes; the slider's U only), the slider block's mass at
    /// the rod's end.
    #[test]
    fn the_offset_slider_crank_file_and_its_shorthand_give_the_same_layout() {
        let general = layout(include_str!("../scenes/linkages/offset-slider-crank-flexible-crank.toml"), "offset").unwrap();
        let shorthand = Scene::parse(
            r#"
            [mechanism]
            type = "slider-crank"
            crank = "60 mm"
            rod = "240 mm"
            offset = "20 mm"
            [drive]
            speed = "600 rpm"
            [material]
            density = "7850 kg/m^3"
            youngs_modulus = "200 GPa"
            [section]
            width = "20 mm"
            depth = "6 mm"
            [model]
            elements_per_link = 2
            [links.coupler]
            rigid = true
            [[lumped_masses]]
            joint = "slider"
            mass = "200 g"
            "#,
            "shorthand",
        )
        .unwrap();
        let linkage = crate::topology::shorthand::expand(&shorthand).unwrap();
        let short = Layout::new(&linkage, &options(), None).unwrap();
        assert_eq!(general.dofs, 11, "{:?}", general.labels);
        assert_eq!(short.dofs, general.dofs);
        let strip = |labels: &[String]| {
            labels
                .iter()
                .map(|s| s.split(['[', '.']).skip(1).collect::<Vec<_>>().join("."))
                .collect::<Vec<_>>()
        };
        assert_eq!(strip(&short.labels), strip(&general.labels));
        for l in [&general, &short] {
            assert_eq!(l.lumped.len(), 1);
            assert!(l.lumped[0].at.0 == 1 && (l.lumped[0].at.1 - 0.24).abs() < 1e-15, "{:?}", l.lumped[0].at);
            assert!(
                l.lumped[0].dofs[0].is_some() && l.lumped[0].dofs[1].is_none(),
                "the slider moves along the guide only"
            );
            assert!((l.lumped[0].mass - 0.2).abs() < 1e-15);
        }
        assert_eq!(general.drive_dof, None);
        assert_eq!(general.elements[0].dofs[2], None, "the crank root slope is held by the rigid drive");
        assert!(general.elements[0].dofs[3].is_some(), "its w'' is free");
    }

    /// A guide at 30°: the slider keeps U and V, held by one row −U sin α + V cos α = 0.
    #[test]
    fn an_oblique_ground_guide_is_a_constraint_row_on_the_normal() {
        let text = include_str!("../scenes/linkages/offset-slider-crank-flexible-crank.toml");
        let oblique = text.replacen("angle = \"0 deg\"", "angle = \"30 deg\"", 1);
        assert_ne!(oblique, text);
        let l = layout(&oblique, "oblique").unwrap();
        assert_eq!(l.dofs, 12);
        assert_eq!(l.guides.len(), 1);
        let ([u, v], [nx, ny]) = l.guides[0];
        assert_eq!([Some(u), Some(v)], l.lumped[0].dofs);
        assert!((nx + 0.5).abs() < 1e-15 && (ny - 0.75f64.sqrt()).abs() < 1e-15, "{nx} {ny}");
    }

    /// The Stephenson III six-bar: the second dyad starts at the coupler's middle node C (node
    /// 2 of 4), which keeps its slopes (a pin between the ends carries a force, not a moment).
    /// Count by hand (quintic): coupler 1 + 4 + 4 (C) + 4 + 3 (B) = 16; rocker (rigid, one
    /// element) w' at each end = 2; link5 1 + 12 + 3 (E) = 16; link6 2: 36.
    #[test]
    fn the_stephenson_coupler_shares_its_middle_node_with_the_second_dyad() {
        let l = layout(include_str!("../scenes/linkages/stephenson-iii-six-bar.toml"), "stephenson").unwrap();
        assert_eq!(l.dofs, 36, "{:?}", l.labels);
        let c = l.joints.iter().find(|(n, _)| *n == "C").unwrap().1;
        let coupler = &l.links[1];
        let middle = &l.elements[coupler.elements.start + 1].dofs[4..8];
        assert_eq!(&middle[..2], &c[..]);
        assert!(middle[2].is_some() && middle[3].is_some(), "w' and w'' free at an interior pin");
        let link5 = &l.elements[l.links[3].elements.start].dofs[..4];
        assert_eq!(&link5[..2], &c[..]);
        assert!(link5[2].is_some() && link5[3].is_none(), "w'' = 0 at link5's pinned end");
        let k = l.joints.iter().position(|(n, _)| *n == "C").unwrap();
        assert!(l.joint_at[k].0 == 3 && l.joint_at[k].1 == 0.0, "{:?}", l.joint_at[k]);
        let bad = include_str!("../scenes/linkages/stephenson-iii-six-bar.toml").replacen(
            "elements = 4
points",
            "elements = 3
points",
            1,
        );
        let err = layout(&bad, "stephenson-3").unwrap_err();
        assert!(err.contains("joint 'C'") && err.contains("3 elements"), "{err}");
    }

    /// What the elastic model cannot hold yet is refused by name.
    #[test]
    fn ternary_links_and_moving_guides_are_refused_with_the_joint_named() {
        let watt = layout(include_str!("../scenes/linkages/watt-ii-six-bar.toml"), "watt").unwrap_err();
        assert!(watt.contains("joint 'C'") && watt.contains("bellcrank"), "{watt}");
        let whitworth = layout(include_str!("../scenes/linkages/whitworth-quick-return.toml"), "whitworth").unwrap_err();
        assert!(whitworth.contains("joint 'slot'") && whitworth.contains("moving guide"), "{whitworth}");
    }
}
