//! `Scenario`, `Edge` and `Evaluation` as Python sees them.

use crate::errors::{guard, IntoPy};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use std::collections::HashMap;
use std::sync::Arc;
use treeik_core as core;

/// A parsed scenario: board, start, targets, the limb's edges and obstacles.
#[pyclass(module = "treeik._core", frozen)]
pub struct Scenario {
    /// The core scenario.
    pub inner: Arc<core::Scenario>,
}

/// One edge of the limb (read-only).
#[pyclass(module = "treeik._core", frozen, get_all)]
#[derive(Clone)]
pub struct Edge {
    /// Place in the tree (`L`, `LR`, ...).
    pub path: String,
    /// Length.
    pub length: f64,
    /// Lowest joint angle, degrees.
    pub min: f64,
    /// Highest joint angle, degrees.
    pub max: f64,
    /// Whether the joint is free (range >= 360; angles wrap).
    pub free: bool,
    /// Depth (1 for the edges leaving the start).
    pub depth: usize,
    /// Whether it is a leaf.
    pub leaf: bool,
}

#[pymethods]
impl Edge {
    fn __repr__(&self) -> String {
        format!(
            "Edge(path={:?}, length={}, min={}, max={})",
            self.path, self.length, self.min, self.max
        )
    }
}

/// The evaluation of one pose.
#[pyclass(module = "treeik._core", frozen)]
pub struct Evaluation {
    paths: Vec<String>,
    leaf_paths: Vec<String>,
    segments: Vec<[f64; 4]>,
    leaf_distances: Vec<f64>,
    edge_violations: Vec<u32>,
    subtree_score: Vec<f64>,
    subtree_violations: Vec<u32>,
    #[pyo3(get)]
    score: f64,
    #[pyo3(get)]
    violations: u32,
    objective: &'static str,
}

#[pymethods]
impl Evaluation {
    /// Edge segments as an `(edges, 4)` array of `x1 y1 x2 y2`, depth-first order.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self.segments.iter().flatten().copied().collect();
        PyArray1::from_vec(py, flat)
            .reshape([self.segments.len(), 4])
            .expect("shape fits")
    }
    /// Distance of each leaf to its target, left to right.
    #[getter]
    fn leaf_distances<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.leaf_distances)
    }
    /// Obstacle segments each edge meets.
    #[getter]
    fn edge_violations<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_slice(py, &self.edge_violations)
    }
    /// Score of the subtree rooted at each edge.
    #[getter]
    fn subtree_scores<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, s) in self.paths.iter().zip(&self.subtree_score) {
            d.set_item(p, *s)?;
        }
        Ok(d)
    }
    /// Violations of the subtree rooted at each edge.
    #[getter]
    fn subtree_violations<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (p, s) in self.paths.iter().zip(&self.subtree_violations) {
            d.set_item(p, *s)?;
        }
        Ok(d)
    }
    /// Leaf paths, left to right (the order of `leaf_distances`).
    #[getter]
    fn leaves(&self) -> Vec<String> {
        self.leaf_paths.clone()
    }
    /// Whether the pose has no violations.
    #[getter]
    fn feasible(&self) -> bool {
        self.violations == 0
    }
    /// Largest leaf distance.
    #[getter]
    fn max_distance(&self) -> f64 {
        self.leaf_distances.iter().copied().fold(0.0, f64::max)
    }
    /// The objective used ("linear" or "squared").
    #[getter]
    fn objective(&self) -> &'static str {
        self.objective
    }
    fn __repr__(&self) -> String {
        format!(
            "Evaluation(score={}, violations={}, max_distance={})",
            self.score,
            self.violations,
            self.max_distance()
        )
    }
}

/// Angles from a mapping path -> angle or a sequence / 1-D array in depth-first order.
pub fn angles_from(sc: &core::Scenario, angles: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(map) = angles.cast::<PyDict>() {
        let map: HashMap<String, f64> = map.extract().map_err(|_| {
            crate::errors::PoseError::new_err(
                "a mapping of angles must map edge paths (str) to degrees (numbers)",
            )
        })?;
        let mut out: Vec<Option<f64>> = vec![None; sc.dof()];
        for (path, a) in &map {
            let i = sc.tree.find(path).ok_or_else(|| {
                crate::errors::to_py(core::Error::UnknownPath { path: path.clone() })
            })?;
            out[i] = Some(*a);
        }
        if let Some(i) = out.iter().position(Option::is_none) {
            return Err(crate::errors::PoseError::new_err(format!(
                "no angle given for edge \"{}\" (a mapping must give every edge's angle)",
                core::error::cut(&sc.tree.edges()[i].path)
            )));
        }
        return Ok(out.into_iter().flatten().collect());
    }
    let v: Vec<f64> = angles.extract().map_err(|_| {
        crate::errors::PoseError::new_err(
            "angles must be a mapping path -> degrees or a sequence of numbers, one per edge",
        )
    })?;
    Ok(v)
}

/// A `(population, edges)` float array from an array or nested sequence of
/// numbers; anything else is a `PoseError`, not a `TypeError`.
fn pose_array<'py>(
    py: Python<'py>,
    angles: &Bound<'py, PyAny>,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    if let Ok(a) = angles.extract::<PyReadonlyArray2<'py, f64>>() {
        return Ok(a);
    }
    let bad = || {
        crate::errors::PoseError::new_err(
            "angles must be a 2-D array (population, edges) of numbers",
        )
    };
    let arr = py
        .import("numpy")?
        .call_method1("asarray", (angles, "float64"))
        .map_err(|_| bad())?;
    let ndim: usize = arr.getattr("ndim")?.extract()?;
    if ndim != 2 {
        return Err(crate::errors::PoseError::new_err(format!(
            "angles must be a 2-D array (population, edges), got {ndim} dimension(s)"
        )));
    }
    arr.extract::<PyReadonlyArray2<'py, f64>>()
        .map_err(|_| bad())
}

/// `angles` as a `(population, edges)` array of poses of a scenario with `dof` edges.
fn poses<'py>(
    py: Python<'py>,
    angles: &Bound<'py, PyAny>,
    dof: usize,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let angles = pose_array(py, angles)?;
    let found = angles.shape()[1];
    if found != dof {
        return Err(crate::errors::to_py(core::Error::AngleCount {
            expected: dof,
            found,
        }));
    }
    Ok(angles)
}

pub fn evaluation_from(ev: &core::Evaluator, e: &core::Evaluation) -> Evaluation {
    let sc = ev.scenario();
    let tree = &sc.tree;
    Evaluation {
        paths: tree.edges().iter().map(|e| e.path.clone()).collect(),
        leaf_paths: tree
            .leaves()
            .iter()
            .map(|&l| tree.edges()[l as usize].path.clone())
            .collect(),
        segments: (0..tree.len())
            .map(|i| {
                let s = ev.edge_segment(e, i);
                [s.a.x, s.a.y, s.b.x, s.b.y]
            })
            .collect(),
        leaf_distances: e.leaf_distances.clone(),
        edge_violations: e.edge_violations.clone(),
        subtree_score: e.subtree_score.clone(),
        subtree_violations: e.subtree_violations.clone(),
        score: e.score,
        violations: e.violations,
        objective: ev.objective().name(),
    }
}

#[pymethods]
impl Scenario {
    /// Read and parse a scenario file. Raises `ScenarioError` (with `file`, `line`).
    #[staticmethod]
    fn load(py: Python<'_>, path: std::path::PathBuf) -> PyResult<Scenario> {
        let sc = guard(|| py.detach(|| core::Scenario::load(&path)).py_err())?;
        Ok(Scenario {
            inner: Arc::new(sc),
        })
    }

    /// Parse scenario text (str or bytes); `name` is used in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, name = "<string>"))]
    fn parse(py: Python<'_>, text: &Bound<'_, PyAny>, name: &str) -> PyResult<Scenario> {
        let bytes: Vec<u8> = if let Ok(s) = text.extract::<String>() {
            s.into_bytes()
        } else if let Ok(b) = text.extract::<Vec<u8>>() {
            b
        } else {
            return Err(crate::errors::ScenarioError::new_err(format!(
                "{name}: scenario text must be str or bytes, not {}",
                text.get_type().name()?
            )));
        };
        let name = name.to_string();
        let sc = guard(|| {
            py.detach(|| core::scenario::parse_bytes(&bytes, &name, &core::Limits::DEFAULT))
                .map_err(|e| crate::errors::to_py(e.into()))
        })?;
        Ok(Scenario {
            inner: Arc::new(sc),
        })
    }

    /// Where the scenario came from (a path or `<string>`).
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    /// Board width.
    #[getter]
    fn width(&self) -> f64 {
        self.inner.width
    }
    /// Board height.
    #[getter]
    fn height(&self) -> f64 {
        self.inner.height
    }
    /// `(width, height)`.
    #[getter]
    fn board(&self) -> (f64, f64) {
        (self.inner.width, self.inner.height)
    }
    /// The start point `(x, y)`.
    #[getter]
    fn start(&self) -> (f64, f64) {
        (self.inner.start.x, self.inner.start.y)
    }
    /// Targets `(x, y)`, one per leaf, left to right.
    #[getter]
    fn targets(&self) -> Vec<(f64, f64)> {
        self.inner.targets.iter().map(|p| (p.x, p.y)).collect()
    }
    /// Edges in depth-first order (the order of a pose's angles).
    #[getter]
    fn edges(&self) -> Vec<Edge> {
        let t = &self.inner.tree;
        t.edges()
            .iter()
            .enumerate()
            .map(|(i, e)| Edge {
                path: e.path.clone(),
                length: e.length,
                min: e.min,
                max: e.max,
                free: e.is_free(),
                depth: e.depth(),
                leaf: t.leaf_index(i).is_some(),
            })
            .collect()
    }
    /// Edge paths in depth-first order.
    #[getter]
    fn paths(&self) -> Vec<String> {
        self.inner
            .tree
            .edges()
            .iter()
            .map(|e| e.path.clone())
            .collect()
    }
    /// Leaf paths, left to right.
    #[getter]
    fn leaves(&self) -> Vec<String> {
        let t = &self.inner.tree;
        t.leaves()
            .iter()
            .map(|&l| t.edges()[l as usize].path.clone())
            .collect()
    }
    /// Obstacle segments `(x1, y1, x2, y2)` from the file (walls not included).
    #[getter]
    fn obstacles(&self) -> Vec<(f64, f64, f64, f64)> {
        self.inner
            .obstacles
            .iter()
            .map(|s| (s.a.x, s.a.y, s.b.x, s.b.y))
            .collect()
    }
    /// The four walls `(x1, y1, x2, y2)`.
    #[getter]
    fn walls(&self) -> Vec<(f64, f64, f64, f64)> {
        self.inner
            .walls()
            .iter()
            .map(|s| (s.a.x, s.a.y, s.b.x, s.b.y))
            .collect()
    }
    /// Maximal depth of the tree.
    #[getter]
    fn depth(&self) -> usize {
        self.inner.tree.depth()
    }
    /// Number of edges (degrees of freedom).
    #[getter]
    fn dof(&self) -> usize {
        self.inner.dof()
    }
    /// For each leaf, the sum of the edge lengths from the start to it.
    #[getter]
    fn reach(&self) -> Vec<f64> {
        self.inner.reach()
    }
    /// Leaf paths whose targets lie beyond their reach (no pose touches them).
    #[getter]
    fn unreachable_leaves(&self) -> Vec<String> {
        let t = &self.inner.tree;
        self.inner
            .unreachable_targets()
            .iter()
            .map(|&i| t.edges()[t.leaves()[i] as usize].path.clone())
            .collect()
    }

    /// The scenario as scenario-file text (parses back to an equal scenario);
    /// `header` lines (comments) replace the line naming where it came from.
    #[pyo3(signature = (header = None))]
    fn to_text(&self, header: Option<Vec<String>>) -> String {
        match header {
            None => self.inner.to_text(),
            Some(h) => self.inner.to_text_with_header(&h),
        }
    }

    /// A scenario from its parts, checked as a scenario file is: `edges` as
    /// `(path, length, min, max)`, `obstacles` as `(x1, y1, x2, y2)`. Raises
    /// `ScenarioError` naming `name` and the line of the written text.
    #[staticmethod]
    #[pyo3(signature = (width, height, start, targets, edges, obstacles = Vec::new(), name = "<parts>"))]
    fn from_parts(
        width: f64,
        height: f64,
        start: (f64, f64),
        targets: Vec<(f64, f64)>,
        edges: Vec<(String, f64, f64, f64)>,
        obstacles: Vec<(f64, f64, f64, f64)>,
        name: &str,
    ) -> PyResult<Scenario> {
        let p = |(x, y): (f64, f64)| core::Point::new(x, y);
        let sc = guard(|| {
            core::Scenario::from_parts(
                name,
                width,
                height,
                p(start),
                targets.into_iter().map(p).collect(),
                edges
                    .into_iter()
                    .map(|(path, length, min, max)| core::Edge {
                        path,
                        length,
                        min,
                        max,
                    })
                    .collect(),
                obstacles
                    .into_iter()
                    .map(|(x1, y1, x2, y2)| core::Segment {
                        a: core::Point::new(x1, y1),
                        b: core::Point::new(x2, y2),
                    })
                    .collect(),
            )
            .py_err()
        })?;
        Ok(Scenario {
            inner: Arc::new(sc),
        })
    }

    /// Statistics of a population given as a `(k, edges)` array of poses,
    /// computed by the engine's own code (the population sorted best first).
    #[pyo3(signature = (angles, generation = 0, evaluations = 0, seconds = 0.0, objective = "linear", walls = true))]
    #[allow(clippy::too_many_arguments)]
    fn statistics<'py>(
        &self,
        py: Python<'py>,
        angles: &Bound<'py, PyAny>,
        generation: u64,
        evaluations: u64,
        seconds: f64,
        objective: &str,
        walls: bool,
    ) -> PyResult<crate::stats::Statistics> {
        let obj = core::Objective::from_name(objective).py_err()?;
        let angles = poses(py, angles, self.inner.dof())?;
        let arr = angles.as_array();
        let poses: Vec<Vec<f64>> = arr.rows().into_iter().map(|r| r.to_vec()).collect();
        let ev = core::Evaluator::new(self.inner.clone(), obj, walls);
        let st = guard(|| {
            py.detach(|| core::Statistics::of_poses(&ev, poses, generation, evaluations, seconds))
                .py_err()
        })?;
        Ok(crate::stats::Statistics::from(&st))
    }

    /// Evaluate one pose: a mapping path -> angle or a sequence of angles in
    /// depth-first order. Angles must lie within their joints' limits.
    #[pyo3(signature = (angles, objective = "linear", walls = true))]
    fn evaluate(
        &self,
        angles: &Bound<'_, PyAny>,
        objective: &str,
        walls: bool,
    ) -> PyResult<Evaluation> {
        let a = angles_from(&self.inner, angles)?;
        let obj = core::Objective::from_name(objective).py_err()?;
        let ev = core::Evaluator::new(self.inner.clone(), obj, walls);
        guard(|| {
            let e = angles.py().detach(|| ev.try_evaluate(&a)).py_err()?;
            Ok(evaluation_from(&ev, &e))
        })
    }

    /// Evaluate a `(population, edges)` array; returns `(scores, violations)` arrays.
    ///
    /// A C-contiguous float64 array is read in place (no copy) with the GIL
    /// released; anything else is converted first.
    #[pyo3(signature = (angles, objective = "linear", walls = true))]
    fn evaluate_many<'py>(
        &self,
        py: Python<'py>,
        angles: &Bound<'py, PyAny>,
        objective: &str,
        walls: bool,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let obj = core::Objective::from_name(objective).py_err()?;
        // The one check of the poses given (shape, and what `poses` refuses).
        let angles = poses(py, angles, self.inner.dof())?;
        let rows = angles.shape()[0];
        let copied: Vec<f64>;
        let flat: &[f64] = match angles.as_slice() {
            Ok(s) => s,
            Err(_) => {
                copied = angles.as_array().iter().copied().collect();
                &copied
            }
        };
        let ev = core::Evaluator::new(self.inner.clone(), obj, walls);
        let mut scores = vec![0.0; rows];
        let mut viol = vec![0u32; rows];
        guard(|| {
            py.detach(|| ev.evaluate_many(flat, &mut scores, &mut viol))
                .py_err()
        })?;
        PyTuple::new(
            py,
            [
                PyArray1::from_vec(py, scores).into_any(),
                PyArray1::from_vec(py, viol).into_any(),
            ],
        )
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(name={:?}, edges={}, leaves={}, depth={}, obstacles={})",
            self.inner.name,
            self.inner.dof(),
            self.inner.targets.len(),
            self.inner.tree.depth(),
            self.inner.obstacles.len()
        )
    }

    fn __eq__(&self, other: &Scenario) -> bool {
        self.inner.width == other.inner.width
            && self.inner.height == other.inner.height
            && self.inner.start == other.inner.start
            && self.inner.targets == other.inner.targets
            && self.inner.tree == other.inner.tree
            && self.inner.obstacles == other.inner.obstacles
    }
}

/// Edge segments `(edges, 4)` of a limb given as edge paths and lengths, posed
/// by `angles` (degrees, in the order of `paths`) from `start`.
#[pyfunction]
#[pyo3(signature = (paths, lengths, angles, start = (0.0, 0.0)))]
pub fn forward_kinematics<'py>(
    py: Python<'py>,
    paths: Vec<String>,
    lengths: Vec<f64>,
    angles: Vec<f64>,
    start: (f64, f64),
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let segs = guard(|| {
        core::kinematics::forward_segments(
            &paths,
            &lengths,
            &angles,
            core::Point::new(start.0, start.1),
        )
        .py_err()
    })?;
    let flat: Vec<f64> = segs
        .iter()
        .flat_map(|s| [s.a.x, s.a.y, s.b.x, s.b.y])
        .collect();
    Ok(PyArray1::from_vec(py, flat)
        .reshape([segs.len(), 4])
        .expect("shape fits"))
}

/// Distance from `segment` `(x1, y1, x2, y2)` to each row of `segments` `(n, 4)`;
/// 0 where they meet.
#[pyfunction]
pub fn segment_distances<'py>(
    py: Python<'py>,
    segment: [f64; 4],
    segments: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let rows = pose_array(py, segments)?;
    if rows.shape()[1] != 4 {
        return Err(crate::errors::PoseError::new_err(
            "segments must be an (n, 4) array",
        ));
    }
    let s = core::Segment {
        a: core::Point::new(segment[0], segment[1]),
        b: core::Point::new(segment[2], segment[3]),
    };
    let out: Vec<f64> = rows
        .as_array()
        .rows()
        .into_iter()
        .map(|r| {
            let t = core::Segment {
                a: core::Point::new(r[0], r[1]),
                b: core::Point::new(r[2], r[3]),
            };
            core::geometry::segment_distance(&s, &t)
        })
        .collect();
    Ok(PyArray1::from_vec(py, out))
}
