//! Lanelets into the scene map: lane and lane-connector polygons (left bound + reversed right bound),
//! roadblocks (the union of same-direction neighbours; lane connectors grouped by the roadblocks they join, as
//! NAVSIM's roadblock connectors), intersections (the union of the connectors of an
//! `<intersection>`, or of lanelets typed `intersection`), stop lines, speed limits, and lanes extended
//! straight past dead ends at the map edge.

use super::xml::RawScenario;
use crate::report::ImportReport;
use crate::stop_lines::{MapStopLines, StopLineTable, geometry_digest};
use geo::{Area, BooleanOps, Buffer, Euclidean, Length, LineString, MultiPolygon, Polygon};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use ztrs_scene::{Lane, Map, MapLayer, MapPolygon, Point, StopLine, TurnDirection};

/// The map plus the lookups the sample builder needs.
pub(crate) struct BuiltMap {
    pub(crate) map: Map,
    /// Lane id → index into `map.lanes`.
    pub(crate) lane_index: HashMap<String, usize>,
    /// Per lane (same order as `map.lanes`): its polygon ring and bounding box.
    pub(crate) lane_rings: Vec<Vec<Point>>,
    pub(crate) lane_boxes: Vec<[f64; 4]>,
    /// Lights: connector id → ids of the lights that govern it (sorted).
    pub(crate) connector_lights: BTreeMap<String, Vec<String>>,
}

fn lerp(a: Point, b: Point, t: f64) -> Point {
    [a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t]
}

/// `n` points spaced evenly by arc length along `line`.
fn resample(line: &[Point], n: usize) -> Vec<Point> {
    let mut cumulative = vec![0.0];
    for w in line.windows(2) {
        let last = cumulative[cumulative.len() - 1];
        cumulative.push(last + (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]));
    }
    let total = cumulative[cumulative.len() - 1];
    if total <= 0.0 || n < 2 {
        return vec![line[0]; n.max(1)];
    }
    let mut out = Vec::with_capacity(n);
    let mut seg = 0;
    for i in 0..n {
        let s = total * i as f64 / (n - 1) as f64;
        while seg + 2 < cumulative.len() && cumulative[seg + 1] < s {
            seg += 1;
        }
        let len = cumulative[seg + 1] - cumulative[seg];
        let t = if len > 0.0 {
            ((s - cumulative[seg]) / len).clamp(0.0, 1.0)
        } else {
            0.0
        };
        out.push(lerp(line[seg], line[seg + 1], t));
    }
    out
}

/// The centre line between two bounds given in the driving direction.
pub(crate) fn centerline(left: &[Point], right: &[Point]) -> Vec<Point> {
    let n = left.len().max(right.len()).max(2);
    let l = resample(left, n);
    let r = resample(right, n);
    l.iter().zip(&r).map(|(a, b)| lerp(*a, *b, 0.5)).collect()
}

/// Left bound followed by the reversed right bound, without repeated consecutive points.
fn lane_ring(left: &[Point], right: &[Point]) -> Vec<Point> {
    let mut ring: Vec<Point> = Vec::with_capacity(left.len() + right.len());
    for p in left.iter().chain(right.iter().rev()) {
        if ring
            .last()
            .is_none_or(|q| (q[0] - p[0]).abs() > 1e-9 || (q[1] - p[1]).abs() > 1e-9)
        {
            ring.push(*p);
        }
    }
    while ring.len() > 1 && ring.first() == ring.last() {
        let _ = ring.pop();
    }
    ring
}

fn bbox(ring: &[Point]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in ring {
        b[0] = b[0].min(p[0]);
        b[1] = b[1].min(p[1]);
        b[2] = b[2].max(p[0]);
        b[3] = b[3].max(p[1]);
    }
    b
}

fn to_geo(ring: &[Point]) -> Polygon<f64> {
    Polygon::new(
        LineString::from(ring.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>()),
        vec![],
    )
}

fn from_geo(multi: &MultiPolygon<f64>) -> Vec<(Vec<Point>, Vec<Vec<Point>>)> {
    let ring = |ls: &LineString<f64>| -> Vec<Point> {
        let mut pts: Vec<Point> = ls.coords().map(|c| [c.x, c.y]).collect();
        if pts.len() > 1 && pts.first() == pts.last() {
            let _ = pts.pop();
        }
        pts
    };
    multi
        .0
        .iter()
        .map(|p| (ring(p.exterior()), p.interiors().iter().map(ring).collect()))
        .filter(|(ext, _)| ext.len() >= 3)
        .collect()
}

/// Union of rings, as polygons with holes. Degenerate rings are left out of the union.
fn union(rings: &[&Vec<Point>]) -> Vec<(Vec<Point>, Vec<Vec<Point>>)> {
    let polygons: Vec<Polygon<f64>> = rings
        .iter()
        .filter(|r| r.len() >= 3)
        .map(|r| to_geo(r))
        .collect();
    let mut acc = MultiPolygon::<f64>(vec![]);
    for polygon in &polygons {
        acc = acc.union(&MultiPolygon(vec![polygon.clone()]));
    }
    from_geo(&acc)
}

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn find(&mut self, i: usize) -> usize {
        let mut root = i;
        while self.0[root] != root {
            root = self.0[root];
        }
        let mut i = i;
        while self.0[i] != root {
            let next = self.0[i];
            self.0[i] = root;
            i = next;
        }
        root
    }
    fn join(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
            self.0[hi] = lo;
        }
    }
}

/// Builds the map of one file. `extend_m` > 0 extends dead-end lanes straight by that length;
/// `fill_gaps_m` > 0 fills slits of the drivable area narrower than that.
pub(crate) fn build(
    raw: &RawScenario,
    extend_m: f64,
    fill_gaps_m: f64,
    stop_lines: Option<&StopLineTable>,
    file: &str,
    report: &mut ImportReport,
) -> BuiltMap {
    let mut lanelets: Vec<_> = Vec::new();
    for lanelet in &raw.lanelets {
        if lanelet.allows_cars {
            lanelets.push(lanelet);
        } else {
            report.skip(
                file,
                format!("lanelet {} (line {})", lanelet.id, lanelet.line),
                "lanelet-not-for-cars",
                "its users exclude cars (e.g. a bicycle lane); not a lane for the ego".into(),
            );
        }
    }
    let ids: BTreeSet<&str> = lanelets.iter().map(|l| l.id.as_str()).collect();

    // Connectors and their turn direction.
    let mut turns: HashMap<&str, Vec<TurnDirection>> = HashMap::new();
    let mut intersection_members: Vec<(String, Vec<&str>)> = Vec::new();
    for intersection in &raw.intersections {
        let mut members = Vec::new();
        for incoming in &intersection.incomings {
            for (list, turn) in [
                (&incoming.left, TurnDirection::Left),
                (&incoming.straight, TurnDirection::Straight),
                (&incoming.right, TurnDirection::Right),
            ] {
                for id in list {
                    if let Some(id) = ids.get(id.as_str()) {
                        let entry = turns.entry(id).or_default();
                        if !entry.contains(&turn) {
                            entry.push(turn);
                        }
                        members.push(*id);
                    }
                }
            }
        }
        members.sort_unstable();
        members.dedup();
        intersection_members.push((intersection.id.clone(), members));
    }
    let typed_intersection: Vec<&str> = lanelets
        .iter()
        .filter(|l| {
            l.types.iter().any(|t| t == "intersection") && !turns.contains_key(l.id.as_str())
        })
        .map(|l| l.id.as_str())
        .collect();
    let is_connector = |id: &str| turns.contains_key(id) || typed_intersection.contains(&id);

    // Roadblocks: same-direction neighbours of the same kind (lane or connector).
    let position: HashMap<&str, usize> = lanelets
        .iter()
        .enumerate()
        .map(|(i, l)| (l.id.as_str(), i))
        .collect();
    let mut groups = UnionFind((0..lanelets.len()).collect());
    for (i, lanelet) in lanelets.iter().enumerate() {
        for (neighbour, same) in lanelet
            .adjacent_left
            .iter()
            .chain(lanelet.adjacent_right.iter())
        {
            if let Some(&j) = position.get(neighbour.as_str())
                && *same
                && is_connector(&lanelet.id) == is_connector(neighbour)
            {
                groups.join(i, j);
            }
        }
    }
    let roadblock_id = |groups: &mut UnionFind, i: usize| -> String {
        let root = groups.find(i);
        let prefix = if is_connector(&lanelets[root].id) {
            "connectors"
        } else {
            "roadblock"
        };
        format!("{prefix}:{}", lanelets[root].id)
    };

    let speed_of_sign: HashMap<&str, f64> = raw
        .speed_signs
        .iter()
        .map(|(id, v)| (id.as_str(), *v))
        .collect();
    let neighbour = |adj: &Option<(String, bool)>| {
        adj.as_ref()
            .filter(|(id, same)| *same && ids.contains(id.as_str()))
            .map(|(id, _)| id.clone())
    };
    let mut lanes: Vec<Lane> = Vec::new();
    for (i, lanelet) in lanelets.iter().enumerate() {
        let turn = match turns.get(lanelet.id.as_str()) {
            Some(set) if set.len() == 1 => set[0],
            // Listed under several turns (SinD lists a right-turn connector as its incoming lane's left
            // and right successor): the turn its centre line makes decides, if it is one of those listed.
            Some(set) => Some(geometric_turn(&centerline(&lanelet.left, &lanelet.right)))
                .filter(|turn| set.contains(turn))
                .unwrap_or(TurnDirection::Unknown),
            None => TurnDirection::Unknown,
        };
        let speed_limit_mps = lanelet.speed_limit.or_else(|| {
            lanelet
                .sign_refs
                .iter()
                .find_map(|r| speed_of_sign.get(r.as_str()).copied())
        });
        lanes.push(Lane {
            id: lanelet.id.clone(),
            is_connector: is_connector(&lanelet.id),
            roadblock_id: roadblock_id(&mut groups, i),
            centerline: centerline(&lanelet.left, &lanelet.right),
            left_boundary: lanelet.left.clone(),
            right_boundary: lanelet.right.clone(),
            successors: lanelet
                .successors
                .iter()
                .filter(|s| ids.contains(s.as_str()))
                .cloned()
                .collect(),
            predecessors: lanelet
                .predecessors
                .iter()
                .filter(|s| ids.contains(s.as_str()))
                .cloned()
                .collect(),
            left_neighbour: neighbour(&lanelet.adjacent_left),
            right_neighbour: neighbour(&lanelet.adjacent_right),
            speed_limit_mps,
            turn,
            synthetic: false,
        });
    }

    regroup_connectors(&mut lanes);

    // Extend dead ends (no successor, not a connector) straight on.
    if extend_m > 0.0 {
        let dead: BTreeSet<String> = lanes
            .iter()
            .filter(|l| l.successors.is_empty() && !l.is_connector)
            .map(|l| l.id.clone())
            .collect();
        let ext_id = |id: &str| format!("{id}~ext");
        let mut extensions = Vec::new();
        for lane in lanes.iter_mut().filter(|l| dead.contains(&l.id)) {
            let extend = |bound: &[Point], dir: Point| -> Vec<Point> {
                let end = bound[bound.len() - 1];
                vec![
                    end,
                    [end[0] + dir[0] * extend_m, end[1] + dir[1] * extend_m],
                ]
            };
            let c = &lane.centerline;
            let (a, b) = (c[c.len() - 2], c[c.len() - 1]);
            let norm = (b[0] - a[0]).hypot(b[1] - a[1]);
            if norm <= 1e-6 {
                continue;
            }
            let dir = [(b[0] - a[0]) / norm, (b[1] - a[1]) / norm];
            let left = extend(&lane.left_boundary, dir);
            let right = extend(&lane.right_boundary, dir);
            let id = ext_id(&lane.id);
            lane.successors.push(id.clone());
            extensions.push(Lane {
                id,
                is_connector: false,
                roadblock_id: lane.roadblock_id.clone(),
                centerline: centerline(&left, &right),
                left_boundary: left,
                right_boundary: right,
                successors: vec![],
                predecessors: vec![lane.id.clone()],
                left_neighbour: lane
                    .left_neighbour
                    .as_ref()
                    .filter(|n| dead.contains(*n))
                    .map(|n| ext_id(n)),
                right_neighbour: lane
                    .right_neighbour
                    .as_ref()
                    .filter(|n| dead.contains(*n))
                    .map(|n| ext_id(n)),
                speed_limit_mps: lane.speed_limit_mps,
                turn: TurnDirection::Unknown,
                synthetic: true,
            });
        }
        lanes.extend(extensions);
    }

    // Stop lines where the recordings say drivers stop (`crate::stop_lines`): the intersection keeps the
    // connectors' rings as the file gives them, so the drivable area does not change.
    let unshifted_rings: HashMap<String, Vec<Point>> = lanes
        .iter()
        .filter(|l| l.is_connector)
        .map(|l| (l.id.clone(), lane_ring(&l.left_boundary, &l.right_boundary)))
        .collect();
    let moved = match stop_lines.and_then(|t| t.map(&geometry_digest(&lanes))) {
        Some(shifts) => shift_connector_starts(&mut lanes, shifts, file, report),
        None => BTreeSet::new(),
    };

    let lane_rings: Vec<Vec<Point>> = lanes
        .iter()
        .map(|l| lane_ring(&l.left_boundary, &l.right_boundary))
        .collect();
    let lane_boxes = lane_rings.iter().map(|r| bbox(r)).collect();
    let lane_index: HashMap<String, usize> = lanes
        .iter()
        .enumerate()
        .map(|(i, l)| (l.id.clone(), i))
        .collect();

    let mut polygons = Vec::new();
    for (lane, ring) in lanes.iter().zip(&lane_rings) {
        if ring.len() < 3 {
            report.skip(
                file,
                format!("lanelet {}", lane.id),
                "lanelet-degenerate",
                "its polygon has fewer than 3 distinct points".into(),
            );
            continue;
        }
        let layer = if lane.is_connector {
            MapLayer::LaneConnector
        } else {
            MapLayer::Lane
        };
        polygons.push(MapPolygon {
            id: lane.id.clone(),
            layer,
            exterior: ring.clone(),
            holes: vec![],
        });
    }
    let mut by_roadblock: BTreeMap<&str, Vec<&Vec<Point>>> = BTreeMap::new();
    for (lane, ring) in lanes.iter().zip(&lane_rings) {
        if !lane.is_connector {
            by_roadblock
                .entry(lane.roadblock_id.as_str())
                .or_default()
                .push(ring);
        }
    }
    let push_union =
        |polygons: &mut Vec<MapPolygon>, id: &str, layer: MapLayer, rings: &[&Vec<Point>]| {
            let parts = union(rings);
            let n = parts.len();
            for (k, (exterior, holes)) in parts.into_iter().enumerate() {
                let id = if n == 1 {
                    id.to_string()
                } else {
                    format!("{id}#{k}")
                };
                polygons.push(MapPolygon {
                    id,
                    layer,
                    exterior,
                    holes,
                });
            }
        };
    for (id, rings) in &by_roadblock {
        push_union(&mut polygons, id, MapLayer::Roadblock, rings);
    }
    let unshifted_ring = |id: &str| -> Option<&Vec<Point>> {
        unshifted_rings
            .get(id)
            .or_else(|| lane_index.get(id).map(|&i| &lane_rings[i]))
    };
    for (id, members) in &intersection_members {
        let rings: Vec<&Vec<Point>> = members.iter().filter_map(|m| unshifted_ring(m)).collect();
        if !rings.is_empty() {
            push_union(
                &mut polygons,
                &format!("intersection:{id}"),
                MapLayer::Intersection,
                &rings,
            );
        }
    }
    if !typed_intersection.is_empty() {
        let rings: Vec<&Vec<Point>> = typed_intersection
            .iter()
            .filter_map(|m| unshifted_ring(m))
            .collect();
        push_union(
            &mut polygons,
            "intersection:typed",
            MapLayer::Intersection,
            &rings,
        );
    }

    if fill_gaps_m > 0.0 {
        let fillers = gap_fillers(&polygons, fill_gaps_m);
        for (k, exterior) in fillers.into_iter().enumerate() {
            polygons.push(MapPolygon {
                id: format!("gap-fill#{k}"),
                layer: MapLayer::Roadblock,
                exterior,
                holes: vec![],
            });
        }
    }

    // Stop lines: their points, or the lanelet's end when the file gives none.
    let mut stop_line_list = Vec::new();
    for lanelet in &lanelets {
        if let Some(points) = &lanelet.stop_line {
            let (start, end) = if points.len() >= 2 {
                (points[0], points[points.len() - 1])
            } else {
                (
                    lanelet.left[lanelet.left.len() - 1],
                    lanelet.right[lanelet.right.len() - 1],
                )
            };
            // A moved stop line sits at the lane's new end.
            let (start, end) = match lane_index.get(&lanelet.id) {
                Some(&i) if moved.contains(&lanelet.id) => {
                    let lane = &lanes[i];
                    (
                        lane.left_boundary[lane.left_boundary.len() - 1],
                        lane.right_boundary[lane.right_boundary.len() - 1],
                    )
                }
                _ => (start, end),
            };
            stop_line_list.push(StopLine {
                lane_id: lanelet.id.clone(),
                start,
                end,
            });
        }
    }

    // Which connectors each light governs: a light referenced by a connector governs it; referenced by an
    // incoming lane it governs the lane's connector successors (restricted by the light's direction).
    let light_direction: HashMap<&str, Option<&str>> = raw
        .lights
        .iter()
        .map(|l| (l.id.as_str(), l.direction.as_deref()))
        .collect();
    let mut connector_lights: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for lanelet in &lanelets {
        for light in &lanelet.light_refs {
            let Some(direction) = light_direction.get(light.as_str()) else {
                continue;
            };
            let governed: Vec<&Lane> = if is_connector(&lanelet.id) {
                lane_index
                    .get(&lanelet.id)
                    .map(|&i| &lanes[i])
                    .into_iter()
                    .collect()
            } else {
                lanelet
                    .successors
                    .iter()
                    .filter_map(|s| lane_index.get(s))
                    .map(|&i| &lanes[i])
                    .filter(|l| l.is_connector)
                    .collect()
            };
            for connector in governed {
                if direction_allows(*direction, connector.turn) {
                    let entry = connector_lights.entry(connector.id.clone()).or_default();
                    entry.push(light.clone());
                    entry.sort();
                    entry.dedup();
                }
            }
        }
    }

    BuiltMap {
        map: Map {
            name: raw.benchmark_id.clone(),
            polygons,
            lanes,
            stop_lines: stop_line_list,
        },
        lane_index,
        lane_rings,
        lane_boxes,
        connector_lights,
    }
}

/// The heading change (rad) beyond which a connector's centre line is a left or right turn.
const TURN_THRESHOLD_RAD: f64 = std::f64::consts::FRAC_PI_4;

/// Left, right or straight by the heading change from the first to the last segment of `line`
/// (more than 45° either way is a turn).
fn geometric_turn(line: &[Point]) -> TurnDirection {
    if line.len() < 2 {
        return TurnDirection::Unknown;
    }
    let change = heading_change(line);
    if change > TURN_THRESHOLD_RAD {
        TurnDirection::Left
    } else if change < -TURN_THRESHOLD_RAD {
        TurnDirection::Right
    } else {
        TurnDirection::Straight
    }
}

fn direction_allows(direction: Option<&str>, turn: TurnDirection) -> bool {
    let Some(direction) = direction else {
        return true;
    };
    if turn == TurnDirection::Unknown {
        return true;
    }
    let d = direction.to_ascii_lowercase();
    match d.as_str() {
        "all" => true,
        _ => match turn {
            TurnDirection::Left => d.contains("left"),
            TurnDirection::Straight => d.contains("straight"),
            TurnDirection::Right => d.contains("right"),
            TurnDirection::Unknown => true,
        },
    }
}

/// Pieces that close gaps narrower than `width` in the drivable area: the morphological closing of the
/// drivable union (grow by width / 2, shrink by width / 2) minus the union. Closing keeps convex corners
/// and outer boundaries where they are; it fills slits between road pieces (NGSIM's lanelets leave 2 cm
/// to 2 m) and rounds concave corners by width / 2. Slivers from the arc approximation are dropped.
fn gap_fillers(polygons: &[MapPolygon], width: f64) -> Vec<Vec<Point>> {
    let drivable: Vec<Polygon<f64>> = polygons
        .iter()
        .filter(|p| p.layer.is_drivable() && p.exterior.len() >= 3)
        .map(|p| {
            let holes = p
                .holes
                .iter()
                .map(|h| LineString::from(h.iter().map(|q| (q[0], q[1])).collect::<Vec<_>>()));
            Polygon::new(to_geo(&p.exterior).exterior().clone(), holes.collect())
        })
        .collect();
    if drivable.is_empty() {
        return vec![];
    }
    let union = geo::unary_union(&drivable);
    let closed = union.buffer(width / 2.0).buffer(-width / 2.0);
    let fill = closed.difference(&union);
    fill.0
        .iter()
        .filter(|p| {
            let area = p.unsigned_area();
            let perimeter = Euclidean.length(p.exterior());
            // Keep pieces with some area and a mean thickness above a centimetre.
            area > 0.05 && perimeter > 0.0 && 2.0 * area / perimeter > 0.01
        })
        .map(|p| {
            let mut ring: Vec<Point> = p.exterior().coords().map(|c| [c.x, c.y]).collect();
            if ring.len() > 1 && ring.first() == ring.last() {
                let _ = ring.pop();
            }
            ring
        })
        .filter(|r| r.len() >= 3)
        .collect()
}

/// NAVSIM's roadblock connectors: the lane connectors that lead from the same incoming roadblock(s) to
/// the same outgoing roadblock(s) form one group (`connectors:<in>><out>`). Grouping connectors by
/// lanelet adjacency instead can chain every connector of a junction into one group, which puts
/// crossing connectors (and their red lights) on the route. A connector whose neighbours are connectors
/// looks one step further; one with no lane before or after keeps a group of its own.
fn regroup_connectors(lanes: &mut [Lane]) {
    let index: HashMap<String, usize> = lanes
        .iter()
        .enumerate()
        .map(|(i, l)| (l.id.clone(), i))
        .collect();
    let roadblocks_via = |ids: &[String], forward: bool| -> BTreeSet<String> {
        let mut out = BTreeSet::new();
        for id in ids {
            let Some(&j) = index.get(id) else { continue };
            let lane = &lanes[j];
            if !lane.is_connector {
                out.insert(lane.roadblock_id.clone());
                continue;
            }
            let next = if forward {
                &lane.successors
            } else {
                &lane.predecessors
            };
            for id2 in next {
                if let Some(&k) = index.get(id2)
                    && !lanes[k].is_connector
                {
                    out.insert(lanes[k].roadblock_id.clone());
                }
            }
        }
        out
    };
    let ids: Vec<Option<String>> = lanes
        .iter()
        .map(|lane| {
            if !lane.is_connector {
                return None;
            }
            let before = roadblocks_via(&lane.predecessors, false);
            let after = roadblocks_via(&lane.successors, true);
            if before.is_empty() && after.is_empty() {
                return Some(format!("connectors:{}", lane.id));
            }
            let join = |set: &BTreeSet<String>| set.iter().cloned().collect::<Vec<_>>().join("+");
            Some(format!("connectors:{}>{}", join(&before), join(&after)))
        })
        .collect();
    for (lane, id) in lanes.iter_mut().zip(ids) {
        if let Some(id) = id {
            lane.roadblock_id = id;
        }
    }
}

fn polyline_length(line: &[Point]) -> f64 {
    line.windows(2)
        .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
        .sum()
}

/// `line` cut at arc length `s` (clamped to the line): the part up to the cut point and the part from it
/// (both contain the cut point; a point within a micrometre of it is not repeated).
fn split_at_length(line: &[Point], s: f64) -> (Vec<Point>, Vec<Point>) {
    let mut walked = 0.0;
    for (i, w) in line.windows(2).enumerate() {
        let len = (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]);
        if walked + len >= s && len > 0.0 {
            let cut = lerp(w[0], w[1], ((s - walked) / len).clamp(0.0, 1.0));
            let close = |p: Point| (p[0] - cut[0]).hypot(p[1] - cut[1]) < 1e-6;
            let mut before = line[..=i].to_vec();
            if !close(before[before.len() - 1]) {
                before.push(cut);
            }
            let mut after = vec![cut];
            after.extend(line[i + 1..].iter().copied().filter(|p| !close(*p)));
            if after.len() < 2 {
                after.push(line[line.len() - 1]);
            }
            return (before, after);
        }
        walked += len;
    }
    (line.to_vec(), vec![line[line.len() - 1]; 2])
}

/// Appends `tail` to `line`, leaving out its first point when `line` already ends there.
fn append_line(line: &mut Vec<Point>, tail: &[Point]) {
    let skip = usize::from(
        line.last()
            .zip(tail.first())
            .is_some_and(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]) < 1e-6),
    );
    line.extend_from_slice(&tail[skip.min(tail.len())..]);
}

/// Moves the connector starts of each approach lane in `shifts` forward by its shift: every connector
/// that leaves the lane loses its first `shift` metres (its bounds cut at the same fraction of their
/// lengths, its centre line at `shift` metres), and the lane gains those metres of its straightest
/// connector, so lane and connectors still meet. Approaches whose connectors also leave another lane, or
/// are shorter than twice the shift, are left as they are (a counted skip). Returns the moved lanes.
fn shift_connector_starts(
    lanes: &mut [Lane],
    shifts: &MapStopLines,
    file: &str,
    report: &mut ImportReport,
) -> BTreeSet<String> {
    let index: HashMap<String, usize> = lanes
        .iter()
        .enumerate()
        .map(|(i, l)| (l.id.clone(), i))
        .collect();
    let mut moved = BTreeSet::new();
    for approach in &shifts.approaches {
        let shift = approach.shift_m;
        if shift <= 0.0 {
            continue;
        }
        let mut skip = |detail: String| {
            report.skip(
                file,
                format!("stop line of lanelet {}", approach.lane),
                "stop-line-not-moved",
                detail,
            );
        };
        let Some(&a) = index
            .get(&approach.lane)
            .filter(|&&a| !lanes[a].is_connector)
        else {
            skip("the stop-line table names a lane this map does not have as an approach".into());
            continue;
        };
        let connectors: Vec<usize> = lanes[a]
            .successors
            .iter()
            .filter_map(|s| index.get(s).copied())
            .filter(|&c| lanes[c].is_connector)
            .collect();
        if connectors.is_empty() {
            skip("the lane has no connector after it".into());
            continue;
        }
        if let Some(&c) = connectors.iter().find(|&&c| {
            lanes[c].predecessors != [approach.lane.clone()]
                || polyline_length(&lanes[c].centerline) < 2.0 * shift
                || polyline_length(&lanes[c].left_boundary) <= 0.0
                || polyline_length(&lanes[c].right_boundary) <= 0.0
        }) {
            skip(format!(
                "connector {} leaves another lane too, or is shorter than twice the {shift} m shift",
                lanes[c].id
            ));
            continue;
        }
        let straightest = connectors
            .iter()
            .copied()
            .min_by(|&x, &y| {
                heading_change(&lanes[x].centerline)
                    .abs()
                    .total_cmp(&heading_change(&lanes[y].centerline).abs())
                    .then(lanes[x].id.cmp(&lanes[y].id))
            })
            .unwrap_or(connectors[0]);
        // (left, right, centre line) of every connector, cut at the shift.
        let cut = |lane: &Lane| {
            let fraction = shift / polyline_length(&lane.centerline);
            let at = |line: &[Point]| split_at_length(line, fraction * polyline_length(line));
            (
                at(&lane.left_boundary),
                at(&lane.right_boundary),
                split_at_length(&lane.centerline, shift),
            )
        };
        let (left, right, centre) = cut(&lanes[straightest]);
        let lane = &mut lanes[a];
        append_line(&mut lane.left_boundary, &left.0);
        append_line(&mut lane.right_boundary, &right.0);
        append_line(&mut lane.centerline, &centre.0);
        for &c in &connectors {
            let (left, right, centre) = cut(&lanes[c]);
            let connector = &mut lanes[c];
            connector.left_boundary = left.1;
            connector.right_boundary = right.1;
            connector.centerline = centre.1;
        }
        let _ = moved.insert(approach.lane.clone());
    }
    report.stop_lines_moved += moved.len();
    moved
}

/// The heading change (rad) from the first to the last segment of `line`.
fn heading_change(line: &[Point]) -> f64 {
    let n = line.len();
    if n < 2 {
        return 0.0;
    }
    let heading = |a: Point, b: Point| (b[1] - a[1]).atan2(b[0] - a[0]);
    ztrs_scene::normalize_angle(heading(line[n - 2], line[n - 1]) - heading(line[0], line[1]))
}
