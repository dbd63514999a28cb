//! CommonRoad XML (2018b and 2020a) into plain records, with line numbers for error messages.
//! Child-element order is never relied on; numbers are parsed as f64.

use crate::commonroad::Envelope;
use crate::error::{Error, Result};
use crate::report::ImportReport;
use roxmltree::{Document, Node};
use std::path::Path;
use ztrs_scene::{LightState, Point};

/// A lanelet as written in the file.
#[derive(Clone, Debug)]
pub(crate) struct RawLanelet {
    pub(crate) id: String,
    pub(crate) line: u32,
    pub(crate) left: Vec<Point>,
    pub(crate) right: Vec<Point>,
    pub(crate) predecessors: Vec<String>,
    pub(crate) successors: Vec<String>,
    /// (id, same driving direction)
    pub(crate) adjacent_left: Option<(String, bool)>,
    pub(crate) adjacent_right: Option<(String, bool)>,
    pub(crate) types: Vec<String>,
    pub(crate) speed_limit: Option<f64>,
    pub(crate) sign_refs: Vec<String>,
    pub(crate) light_refs: Vec<String>,
    /// `Some(points)` when the lanelet has a stop line; the points may be empty (the line then lies at
    /// the lanelet's end).
    pub(crate) stop_line: Option<Vec<Point>>,
    /// `false` when the users listed exclude cars (bicycle-only lanes of SinD).
    pub(crate) allows_cars: bool,
}

/// One recorded state of an obstacle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct RawState {
    pub(crate) step: i64,
    pub(crate) x: f64,
    pub(crate) y: f64,
    pub(crate) heading: f64,
    pub(crate) velocity: Option<f64>,
    pub(crate) acceleration: Option<f64>,
}

/// An obstacle with its states sorted by time step, duplicates removed.
#[derive(Clone, Debug)]
pub(crate) struct RawObstacle {
    pub(crate) id: String,
    pub(crate) line: u32,
    pub(crate) kind: String,
    pub(crate) length: f64,
    pub(crate) width: f64,
    pub(crate) states: Vec<RawState>,
}

/// A traffic light's cycle.
#[derive(Clone, Debug)]
pub(crate) struct RawLight {
    pub(crate) id: String,
    pub(crate) cycle: Vec<(i64, LightState)>,
    pub(crate) offset: i64,
    pub(crate) active: bool,
    pub(crate) direction: Option<String>,
}

impl RawLight {
    /// The state at file time step `step`.
    pub(crate) fn state_at(&self, step: i64) -> LightState {
        let total: i64 = self.cycle.iter().map(|(d, _)| *d).sum();
        if !self.active || total <= 0 {
            return LightState::Unknown;
        }
        let mut phase = (step - self.offset).rem_euclid(total);
        for (duration, state) in &self.cycle {
            if phase < *duration {
                return *state;
            }
            phase -= duration;
        }
        LightState::Unknown
    }
}

/// An intersection's incomings: (incoming lanelets, successors left, straight, right).
#[derive(Clone, Debug, Default)]
pub(crate) struct RawIncoming {
    pub(crate) left: Vec<String>,
    pub(crate) straight: Vec<String>,
    pub(crate) right: Vec<String>,
}

#[derive(Clone, Debug)]
pub(crate) struct RawIntersection {
    pub(crate) id: String,
    pub(crate) incomings: Vec<RawIncoming>,
}

/// Everything the importer uses from one file.
#[derive(Clone, Debug)]
pub(crate) struct RawScenario {
    pub(crate) benchmark_id: String,
    pub(crate) version: String,
    pub(crate) source: String,
    pub(crate) header_dt: f64,
    pub(crate) lanelets: Vec<RawLanelet>,
    pub(crate) obstacles: Vec<RawObstacle>,
    pub(crate) lights: Vec<RawLight>,
    pub(crate) intersections: Vec<RawIntersection>,
    /// Speed limits (m/s) by traffic-sign id.
    pub(crate) speed_signs: Vec<(String, f64)>,
}

struct Ctx<'a> {
    path: &'a Path,
    file: String,
    doc: &'a Document<'a>,
    envelope: &'a Envelope,
}

impl Ctx<'_> {
    /// `value` of `field` if |value| ≤ `limit` (the envelope's `name`), else the located refusal.
    fn within(
        &self,
        node: Node<'_, '_>,
        element: &str,
        field: &str,
        value: f64,
        limit: f64,
        name: &str,
    ) -> Result<f64> {
        if value.abs() <= limit {
            Ok(value)
        } else {
            Err(self.invalid(
                node,
                element,
                field,
                format!("{value} is outside ±{limit} (commonroad.envelope.{name})"),
            ))
        }
    }

    fn line(&self, node: Node<'_, '_>) -> u32 {
        self.doc.text_pos_at(node.range().start).row
    }

    fn invalid(
        &self,
        node: Node<'_, '_>,
        element: &str,
        field: &str,
        reason: impl Into<String>,
    ) -> Error {
        Error::Invalid {
            path: self.path.to_path_buf(),
            line: self.line(node),
            element: element.to_string(),
            field: field.to_string(),
            reason: reason.into(),
        }
    }
}

fn child<'a, 'i>(node: Node<'a, 'i>, name: &str) -> Option<Node<'a, 'i>> {
    node.children()
        .find(|c| c.is_element() && c.tag_name().name() == name)
}

fn children<'a, 'i>(node: Node<'a, 'i>, name: &'static str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

fn text<'a>(node: Node<'a, '_>) -> &'a str {
    node.text().unwrap_or("").trim()
}

/// The number in `<name><exact>v</exact></name>` or `<name>v</name>`.
fn exact_value(
    ctx: &Ctx<'_>,
    parent: Node<'_, '_>,
    name: &str,
    element: &str,
) -> Result<Option<f64>> {
    let Some(node) = child(parent, name) else {
        return Ok(None);
    };
    let value_node = child(node, "exact").unwrap_or(node);
    let raw = text(value_node);
    if raw.is_empty() {
        if child(node, "intervalStart").is_some() {
            return Err(ctx.invalid(
                node,
                element,
                name,
                "an interval where an exact value is expected",
            ));
        }
        return Err(ctx.invalid(node, element, name, "empty value"));
    }
    let value: f64 = raw
        .parse()
        .map_err(|_| ctx.invalid(node, element, name, format!("`{raw}` is not a number")))?;
    if !value.is_finite() {
        return Err(ctx.invalid(node, element, name, format!("non-finite value `{raw}`")));
    }
    Ok(Some(value))
}

fn points(ctx: &Ctx<'_>, parent: Node<'_, '_>, element: &str, field: &str) -> Result<Vec<Point>> {
    let mut out = Vec::new();
    let limit = ctx.envelope.max_abs_coordinate_m;
    for point in children(parent, "point") {
        let x = exact_value(ctx, point, "x", element)?;
        let y = exact_value(ctx, point, "y", element)?;
        match (x, y) {
            (Some(x), Some(y)) => out.push([
                ctx.within(point, element, "x", x, limit, "max_abs_coordinate_m")?,
                ctx.within(point, element, "y", y, limit, "max_abs_coordinate_m")?,
            ]),
            _ => return Err(ctx.invalid(point, element, field, "point without x or y")),
        }
    }
    Ok(out)
}

fn refs(node: Node<'_, '_>, name: &'static str) -> Vec<String> {
    children(node, name)
        .filter_map(|c| c.attribute("ref").map(str::to_string))
        .collect()
}

fn adjacent(node: Node<'_, '_>, name: &str) -> Option<(String, bool)> {
    let adj = child(node, name)?;
    Some((
        adj.attribute("ref")?.to_string(),
        adj.attribute("drivingDir") != Some("opposite"),
    ))
}

const KNOWN_TOP_LEVEL: &[&str] = &[
    "location",
    "scenarioTags",
    "lanelet",
    "trafficSign",
    "trafficLight",
    "intersection",
    "obstacle",
    "dynamicObstacle",
    "staticObstacle",
    "environmentObstacle",
    "phantomObstacle",
    "planningProblem",
];

/// Parses a CommonRoad document. Lanelets and obstacles that cannot be used are skipped and counted in
/// `report`; malformed XML and values that make the whole file unusable are errors.
pub(crate) fn parse(
    text_in: &str,
    path: &Path,
    envelope: &Envelope,
    report: &mut ImportReport,
) -> Result<RawScenario> {
    let doc = Document::parse(text_in).map_err(|e| {
        let pos = e.pos();
        Error::Xml {
            path: path.to_path_buf(),
            line: pos.row,
            column: pos.col,
            message: e.to_string(),
        }
    })?;
    let ctx = Ctx {
        path,
        file: path.display().to_string(),
        doc: &doc,
        envelope,
    };
    let root = doc.root_element();
    if root.tag_name().name() != "commonRoad" {
        return Err(ctx.invalid(
            root,
            "document",
            "root",
            format!("expected <commonRoad>, found <{}>", root.tag_name().name()),
        ));
    }
    let version = root
        .attribute("commonRoadVersion")
        .unwrap_or("")
        .to_string();
    if !matches!(version.as_str(), "2018b" | "2020a") {
        return Err(ctx.invalid(
            root,
            "commonRoad",
            "commonRoadVersion",
            format!("`{version}` is not 2018b or 2020a"),
        ));
    }
    let header_dt: f64 = root
        .attribute("timeStepSize")
        .and_then(|s| s.trim().parse().ok())
        .filter(|dt: &f64| dt.is_finite() && *dt > 0.0)
        .ok_or_else(|| {
            ctx.invalid(
                root,
                "commonRoad",
                "timeStepSize",
                "missing or not a positive number",
            )
        })?;
    let header_dt = ctx.within(
        root,
        "commonRoad",
        "timeStepSize",
        header_dt,
        envelope.max_time_step_size_s,
        "max_time_step_size_s",
    )?;
    let mut scenario = RawScenario {
        benchmark_id: root.attribute("benchmarkID").unwrap_or("").to_string(),
        version,
        source: root.attribute("source").unwrap_or("").to_string(),
        header_dt,
        lanelets: Vec::new(),
        obstacles: Vec::new(),
        lights: Vec::new(),
        intersections: Vec::new(),
        speed_signs: Vec::new(),
    };
    if scenario.benchmark_id.is_empty() {
        scenario.benchmark_id = path
            .file_name()
            .map(|n| {
                n.to_string_lossy()
                    .split('.')
                    .next()
                    .unwrap_or("")
                    .to_string()
            })
            .unwrap_or_default();
    }
    for node in root.children().filter(Node::is_element) {
        let name = node.tag_name().name();
        match name {
            "lanelet" => {
                if let Some(lanelet) = parse_lanelet(&ctx, node, report)? {
                    scenario.lanelets.push(lanelet);
                }
            }
            "obstacle" | "dynamicObstacle" | "staticObstacle" => {
                if let Some(obstacle) = parse_obstacle(&ctx, node, report)? {
                    scenario.obstacles.push(obstacle);
                }
            }
            "trafficLight" => scenario.lights.push(parse_light(&ctx, node)?),
            "intersection" => scenario.intersections.push(parse_intersection(node)),
            "trafficSign" => {
                let id = node.attribute("id").unwrap_or("").to_string();
                for element in children(node, "trafficSignElement") {
                    let sign = child(element, "trafficSignID").map(text).unwrap_or("");
                    // US R2-1 and German 274 are speed limits; their value is in m/s.
                    if sign == "R2-1" || sign == "274" {
                        let value = child(element, "additionalValue").map(text).unwrap_or("");
                        match value.parse::<f64>() {
                            Ok(v) if v.is_finite() && v > 0.0 && v <= envelope.max_speed_mps => {
                                scenario.speed_signs.push((id.clone(), v))
                            }
                            _ => report.skip(
                                &ctx.file,
                                format!("trafficSign {id}"),
                                "bad-speed-limit",
                                format!(
                                    "speed limit value `{value}` is not a positive number up to \
                                     {} m/s (commonroad.envelope.max_speed_mps)",
                                    envelope.max_speed_mps
                                ),
                            ),
                        }
                    }
                }
            }
            other if KNOWN_TOP_LEVEL.contains(&other) => {}
            other => report.skip(
                &ctx.file,
                format!("<{other}> at line {}", ctx.line(node)),
                "unknown-element",
                "element not in the CommonRoad 2018b/2020a formats this importer reads".into(),
            ),
        }
    }
    check_structure(&mut scenario, &ctx.file, report);
    Ok(scenario)
}

/// The faults of a file's structure, each a counted skip: a second lanelet or obstacle with an id
/// already used (the first is kept), an obstacle whose id is a lanelet's (CommonRoad ids are unique
/// across elements; the obstacle is dropped), and a lanelet reference (predecessor, successor,
/// adjacent) to no lanelet of the file (the reference is dropped).
fn check_structure(scenario: &mut RawScenario, file: &str, report: &mut ImportReport) {
    let mut seen = std::collections::HashSet::new();
    scenario.lanelets.retain(|l| {
        let first = seen.insert(l.id.clone());
        if !first {
            report.skip(
                file,
                format!("lanelet {}", l.id),
                "lanelet-duplicate-id",
                format!(
                    "line {}: a second lanelet with this id (the first is kept)",
                    l.line
                ),
            );
        }
        first
    });
    let lanelets = seen;
    for l in &mut scenario.lanelets {
        let element = format!("lanelet {}", l.id);
        let mut dangling = |kind: &str, r: &str| {
            report.skip(
                file,
                element.clone(),
                "lanelet-missing-reference",
                format!(
                    "line {}: {kind} {r} is not a lanelet of the file (the reference is dropped)",
                    l.line
                ),
            );
        };
        l.predecessors.retain(|r| {
            lanelets.contains(r) || {
                dangling("predecessor", r);
                false
            }
        });
        l.successors.retain(|r| {
            lanelets.contains(r) || {
                dangling("successor", r);
                false
            }
        });
        for (kind, side) in [
            ("adjacentLeft", &mut l.adjacent_left),
            ("adjacentRight", &mut l.adjacent_right),
        ] {
            if let Some((r, _)) = side.as_ref()
                && !lanelets.contains(r)
            {
                dangling(kind, r);
                *side = None;
            }
        }
    }
    let mut obstacles = std::collections::HashSet::new();
    scenario.obstacles.retain(|o| {
        let (reason, detail) = if lanelets.contains(&o.id) {
            ("obstacle-id-conflict", "its id is also a lanelet's")
        } else if !obstacles.insert(o.id.clone()) {
            (
                "obstacle-duplicate-id",
                "a second obstacle with this id (the first is kept)",
            )
        } else {
            return true;
        };
        report.skip(
            file,
            format!("obstacle {}", o.id),
            reason,
            format!("line {}: {detail}", o.line),
        );
        false
    });
}

fn parse_lanelet(
    ctx: &Ctx<'_>,
    node: Node<'_, '_>,
    report: &mut ImportReport,
) -> Result<Option<RawLanelet>> {
    let id = node
        .attribute("id")
        .map(str::to_string)
        .ok_or_else(|| ctx.invalid(node, "lanelet", "id", "missing id attribute"))?;
    let element = format!("lanelet {id}");
    let bound = |name: &str| -> Result<Vec<Point>> {
        match child(node, name) {
            Some(b) => points(ctx, b, &element, name),
            None => Ok(Vec::new()),
        }
    };
    let (left, right) = match (bound("leftBound"), bound("rightBound")) {
        (Ok(l), Ok(r)) => (l, r),
        (Err(e), _) | (_, Err(e)) => {
            report.skip(&ctx.file, element, "lanelet-bad-point", e.to_string());
            return Ok(None);
        }
    };
    if left.len() < 2 || right.len() < 2 {
        report.skip(
            &ctx.file,
            element,
            "lanelet-too-few-points",
            format!(
                "bounds have {} and {} points, at least 2 each are needed",
                left.len(),
                right.len()
            ),
        );
        return Ok(None);
    }
    let max_speed = ctx.envelope.max_speed_mps;
    let speed_limit = match exact_value(ctx, node, "speedLimit", &element).and_then(|v| {
        v.map(|v| ctx.within(node, &element, "speedLimit", v, max_speed, "max_speed_mps"))
            .transpose()
    }) {
        Ok(v) => v.filter(|v| *v > 0.0),
        Err(e) => {
            report.skip(&ctx.file, element.clone(), "bad-speed-limit", e.to_string());
            None
        }
    };
    let stop_line = match child(node, "stopLine") {
        Some(stop) => match points(ctx, stop, &element, "stopLine") {
            Ok(p) => Some(p),
            Err(e) => {
                report.skip(&ctx.file, element.clone(), "bad-stop-line", e.to_string());
                None
            }
        },
        None => None,
    };
    let mut light_refs = refs(node, "trafficLightRef");
    if let Some(stop) = child(node, "stopLine") {
        light_refs.extend(refs(stop, "trafficLightRef"));
    }
    light_refs.sort();
    light_refs.dedup();
    let users: Vec<&str> = children(node, "userOneWay")
        .chain(children(node, "userBidirectional"))
        .map(text)
        .collect();
    let allows_cars = users.is_empty() || users.iter().any(|u| *u == "car" || *u == "vehicle");
    Ok(Some(RawLanelet {
        line: ctx.line(node),
        left,
        right,
        predecessors: refs(node, "predecessor"),
        successors: refs(node, "successor"),
        adjacent_left: adjacent(node, "adjacentLeft"),
        adjacent_right: adjacent(node, "adjacentRight"),
        types: children(node, "laneletType")
            .map(|t| text(t).to_string())
            .collect(),
        speed_limit,
        sign_refs: refs(node, "trafficSignRef"),
        light_refs,
        stop_line,
        allows_cars,
        id,
    }))
}

fn parse_state(ctx: &Ctx<'_>, node: Node<'_, '_>, element: &str) -> Result<RawState> {
    let position =
        child(node, "position").ok_or_else(|| ctx.invalid(node, element, "position", "missing"))?;
    let point = child(position, "point").ok_or_else(|| {
        ctx.invalid(
            position,
            element,
            "position",
            "expected a <point> (shapes are not supported)",
        )
    })?;
    let require = |parent: Node<'_, '_>, name: &str| -> Result<f64> {
        exact_value(ctx, parent, name, element)?
            .ok_or_else(|| ctx.invalid(parent, element, name, "missing"))
    };
    let e = ctx.envelope;
    let step = require(node, "time")?;
    if step.fract() != 0.0 {
        return Err(ctx.invalid(
            node,
            element,
            "time",
            format!("time step {step} is not an integer"),
        ));
    }
    if step < 0.0 {
        return Err(ctx.invalid(
            node,
            element,
            "time",
            format!("time step {step} is negative (time steps start at 0)"),
        ));
    }
    let step = ctx.within(
        node,
        element,
        "time",
        step,
        e.max_time_step,
        "max_time_step",
    )?;
    let coordinate = |name: &str| -> Result<f64> {
        ctx.within(
            point,
            element,
            name,
            require(point, name)?,
            e.max_abs_coordinate_m,
            "max_abs_coordinate_m",
        )
    };
    let optional = |name: &str, limit: f64, limit_name: &str| -> Result<Option<f64>> {
        exact_value(ctx, node, name, element)?
            .map(|v| ctx.within(node, element, name, v, limit, limit_name))
            .transpose()
    };
    Ok(RawState {
        step: step as i64,
        x: coordinate("x")?,
        y: coordinate("y")?,
        heading: ctx.within(
            node,
            element,
            "orientation",
            require(node, "orientation")?,
            e.max_abs_orientation_rad,
            "max_abs_orientation_rad",
        )?,
        velocity: optional("velocity", e.max_speed_mps, "max_speed_mps")?,
        acceleration: optional(
            "acceleration",
            e.max_abs_acceleration_mps2,
            "max_abs_acceleration_mps2",
        )?,
    })
}

fn parse_obstacle(
    ctx: &Ctx<'_>,
    node: Node<'_, '_>,
    report: &mut ImportReport,
) -> Result<Option<RawObstacle>> {
    let id = node
        .attribute("id")
        .map(str::to_string)
        .ok_or_else(|| ctx.invalid(node, node.tag_name().name(), "id", "missing id attribute"))?;
    let element = format!("{} {id}", node.tag_name().name());
    let kind = child(node, "type")
        .map(|t| text(t).to_string())
        .unwrap_or_default();
    let shape = child(node, "shape");
    let size = shape.and_then(|s| {
        if let Some(rect) = child(s, "rectangle") {
            let l = child(rect, "length").map(text)?.parse::<f64>().ok()?;
            let w = child(rect, "width").map(text)?.parse::<f64>().ok()?;
            Some((l, w))
        } else if let Some(circle) = child(s, "circle") {
            let r = child(circle, "radius").map(text)?.parse::<f64>().ok()?;
            Some((2.0 * r, 2.0 * r))
        } else {
            None
        }
    });
    let Some((length, width)) =
        size.filter(|&(l, w): &(f64, f64)| l.is_finite() && w.is_finite() && l > 0.0 && w > 0.0)
    else {
        report.skip(
            &ctx.file,
            element,
            "obstacle-bad-shape",
            "no rectangle or circle with a positive size".into(),
        );
        return Ok(None);
    };
    let largest = ctx.envelope.max_object_size_m;
    if length > largest || width > largest {
        report.skip(
            &ctx.file,
            element,
            "obstacle-bad-shape",
            format!(
                "{length} x {width} m is larger than {largest} m (commonroad.envelope.max_object_size_m)"
            ),
        );
        return Ok(None);
    }
    let mut states = Vec::new();
    let initial = child(node, "initialState");
    let trajectory_states: Vec<Node<'_, '_>> = child(node, "trajectory")
        .map(|t| children(t, "state").collect())
        .unwrap_or_default();
    for state_node in initial.into_iter().chain(trajectory_states) {
        match parse_state(ctx, state_node, &element) {
            Ok(s) => states.push(s),
            Err(e) => {
                report.skip(&ctx.file, element, "obstacle-bad-state", e.to_string());
                return Ok(None);
            }
        }
    }
    if states.is_empty() {
        report.skip(
            &ctx.file,
            element,
            "obstacle-without-states",
            "no initial state and no trajectory".into(),
        );
        return Ok(None);
    }
    // Some files repeat the initial state's time step as the first trajectory state: keep the first.
    // Two different states at one time step are a fault of the file, not a gap.
    states.sort_by_key(|s| s.step);
    if let Some(w) = states.windows(2).find(|w| {
        w[0].step == w[1].step && (w[0].x, w[0].y, w[0].heading) != (w[1].x, w[1].y, w[1].heading)
    }) {
        report.skip(
            &ctx.file,
            element,
            "obstacle-bad-state",
            format!(
                "two different states at time step {} ({}, {} and {}, {})",
                w[0].step, w[0].x, w[0].y, w[1].x, w[1].y
            ),
        );
        return Ok(None);
    }
    states.dedup_by_key(|s| s.step);
    Ok(Some(RawObstacle {
        id,
        line: ctx.line(node),
        kind,
        length,
        width,
        states,
    }))
}

fn parse_light(ctx: &Ctx<'_>, node: Node<'_, '_>) -> Result<RawLight> {
    let id = node.attribute("id").unwrap_or("").to_string();
    let element = format!("trafficLight {id}");
    let mut cycle = Vec::new();
    let mut offset = 0;
    if let Some(cycle_node) = child(node, "cycle") {
        for entry in children(cycle_node, "cycleElement") {
            let duration = child(entry, "duration").map(text).unwrap_or("");
            let duration: f64 = duration.parse().map_err(|_| {
                ctx.invalid(
                    entry,
                    &element,
                    "duration",
                    format!("`{duration}` is not a number"),
                )
            })?;
            if !(duration.is_finite() && duration >= 0.0 && duration.fract() == 0.0) {
                return Err(ctx.invalid(
                    entry,
                    &element,
                    "duration",
                    "expected a whole number of time steps",
                ));
            }
            let duration = ctx.within(
                entry,
                &element,
                "duration",
                duration,
                ctx.envelope.max_time_step,
                "max_time_step",
            )?;
            let color = child(entry, "color").map(text).unwrap_or("");
            let state = match color {
                "red" => LightState::Red,
                "redYellow" => LightState::RedYellow,
                "yellow" => LightState::Yellow,
                "green" => LightState::Green,
                "inactive" => LightState::Unknown,
                other => {
                    return Err(ctx.invalid(
                        entry,
                        &element,
                        "color",
                        format!("unknown colour `{other}`"),
                    ));
                }
            };
            cycle.push((duration as i64, state));
        }
        if let Some(off) = child(cycle_node, "timeOffset") {
            let raw = text(off);
            let value = raw
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && v.fract() == 0.0)
                .ok_or_else(|| {
                    ctx.invalid(
                        off,
                        &element,
                        "timeOffset",
                        format!("`{raw}` is not a whole number"),
                    )
                })?;
            offset = ctx.within(
                off,
                &element,
                "timeOffset",
                value,
                ctx.envelope.max_time_step,
                "max_time_step",
            )? as i64;
        }
    }
    let active = child(node, "active").map(text) != Some("false");
    Ok(RawLight {
        id,
        cycle,
        offset,
        active,
        direction: child(node, "direction").map(|d| text(d).to_string()),
    })
}

fn parse_intersection(node: Node<'_, '_>) -> RawIntersection {
    RawIntersection {
        id: node.attribute("id").unwrap_or("").to_string(),
        incomings: children(node, "incoming")
            .map(|inc| RawIncoming {
                left: refs(inc, "successorsLeft"),
                straight: refs(inc, "successorsStraight"),
                right: refs(inc, "successorsRight"),
            })
            .collect(),
    }
}
