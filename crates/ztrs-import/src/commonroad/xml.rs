//! CommonRoad XML (2018b and 2020a) into plain records, with line numbers for error messages.
//! Child-element order is never relied on; numbers are parsed as f64.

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
}

impl Ctx<'_> {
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
    for point in children(parent, "point") {
        let x = exact_value(ctx, point, "x", element)?;
        let y = exact_value(ctx, point, "y", element)?;
        match (x, y) {
            (Some(x), Some(y)) => out.push([x, y]),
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
pub(crate) fn parse(text_in: &str, path: &Path, report: &mut ImportReport) -> Result<RawScenario> {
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
                            Ok(v) if v.is_finite() && v > 0.0 => {
                                scenario.speed_signs.push((id.clone(), v))
                            }
                            _ => report.skip(
                                &ctx.file,
                                format!("trafficSign {id}"),
                                "bad-speed-limit",
                                format!("speed limit value `{value}` is not a positive number"),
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
    Ok(scenario)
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
    let speed_limit = match exact_value(ctx, node, "speedLimit", &element) {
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
    let step = require(node, "time")?;
    if step.fract() != 0.0 {
        return Err(ctx.invalid(
            node,
            element,
            "time",
            format!("time step {step} is not an integer"),
        ));
    }
    Ok(RawState {
        step: step as i64,
        x: require(point, "x")?,
        y: require(point, "y")?,
        heading: require(node, "orientation")?,
        velocity: exact_value(ctx, node, "velocity", element)?,
        acceleration: exact_value(ctx, node, "acceleration", element)?,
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
    states.sort_by_key(|s| s.step);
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
            offset = raw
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
                })? as i64;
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
