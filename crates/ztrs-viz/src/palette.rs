//! The colours of the picture, in one place so the legend, the drawing and the tests agree.

use ztrs_scene::{AgentClass, LightState};

/// A straight (not premultiplied) RGBA colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rgba(pub(crate) u8, pub(crate) u8, pub(crate) u8, pub(crate) u8);

impl Rgba {
    /// An opaque colour.
    pub(crate) const fn rgb(r: u8, g: u8, b: u8) -> Self {
        Rgba(r, g, b, 255)
    }

    /// The same colour with alpha `a`.
    pub(crate) const fn alpha(self, a: u8) -> Self {
        Rgba(self.0, self.1, self.2, a)
    }
}

pub(crate) const BACKGROUND: Rgba = Rgba::rgb(0x1c, 0x1e, 0x22);
pub(crate) const ROADBLOCK: Rgba = Rgba::rgb(0x3b, 0x3f, 0x47);
pub(crate) const INTERSECTION: Rgba = Rgba::rgb(0x3a, 0x46, 0x5c);
pub(crate) const CARPARK: Rgba = Rgba::rgb(0x35, 0x4a, 0x4a);
pub(crate) const LANE_OUTLINE: Rgba = Rgba(0x8e, 0x94, 0xa0, 170);
pub(crate) const CONNECTOR_OUTLINE: Rgba = Rgba(0x6f, 0x86, 0xa8, 110);
pub(crate) const CENTERLINE: Rgba = Rgba(0xc8, 0xcc, 0xd4, 80);
pub(crate) const CENTERLINE_ARROW: Rgba = Rgba(0xc8, 0xcc, 0xd4, 150);
pub(crate) const STOP_LINE: Rgba = Rgba::rgb(0xff, 0xff, 0xff);
pub(crate) const ROUTE_TINT: Rgba = Rgba(0x2f, 0x8f, 0xff, 56);
pub(crate) const ROUTE_LINE: Rgba = Rgba::rgb(0x22, 0xe6, 0xf0);

pub(crate) const LIGHT_RED: Rgba = Rgba::rgb(0xff, 0x3b, 0x30);
pub(crate) const LIGHT_RED_YELLOW: Rgba = Rgba::rgb(0xff, 0x95, 0x00);
pub(crate) const LIGHT_YELLOW: Rgba = Rgba::rgb(0xff, 0xe0, 0x0a);
pub(crate) const LIGHT_GREEN: Rgba = Rgba::rgb(0x30, 0xd1, 0x58);
pub(crate) const LIGHT_UNKNOWN: Rgba = Rgba::rgb(0x8e, 0x8e, 0x93);

pub(crate) const VEHICLE: Rgba = Rgba::rgb(0x5a, 0x9c, 0xff);
pub(crate) const PEDESTRIAN: Rgba = Rgba::rgb(0xc0, 0x8c, 0xff);
pub(crate) const BICYCLE: Rgba = Rgba::rgb(0x3d, 0xd6, 0xa3);
pub(crate) const STATIC_OBJECT: Rgba = Rgba::rgb(0xb0, 0x98, 0x7a);
/// The heading tick on an agent box.
pub(crate) const AGENT_TICK: Rgba = Rgba(0x10, 0x12, 0x16, 230);

pub(crate) const EGO: Rgba = Rgba::rgb(0xff, 0x2e, 0xd9);
pub(crate) const EGO_OUTLINE: Rgba = Rgba::rgb(0xff, 0xff, 0xff);
pub(crate) const EGO_FUTURE: Rgba = Rgba(0xff, 0xff, 0xff, 230);
pub(crate) const REFERENCE_PLAN: Rgba = Rgba::rgb(0xff, 0x9a, 0x1f);

pub(crate) const LEGEND_PANEL: Rgba = Rgba(0x0c, 0x0d, 0x10, 200);
pub(crate) const LEGEND_INK: Rgba = Rgba::rgb(0xf0, 0xf0, 0xf0);

/// The fill colour of an agent class.
pub(crate) fn agent(class: AgentClass) -> Rgba {
    match class {
        AgentClass::Vehicle => VEHICLE,
        AgentClass::Pedestrian => PEDESTRIAN,
        AgentClass::Bicycle => BICYCLE,
        AgentClass::TrafficCone
        | AgentClass::Barrier
        | AgentClass::CzoneSign
        | AgentClass::GenericObject => STATIC_OBJECT,
    }
}

/// The colour of a traffic-light state.
pub(crate) fn light(state: LightState) -> Rgba {
    match state {
        LightState::Red => LIGHT_RED,
        LightState::RedYellow => LIGHT_RED_YELLOW,
        LightState::Yellow => LIGHT_YELLOW,
        LightState::Green => LIGHT_GREEN,
        LightState::Unknown => LIGHT_UNKNOWN,
    }
}

/// The colour a trajectory of `score` is drawn in, as RGB (for a legend drawn elsewhere).
pub fn score_rgb(score: f32) -> [u8; 3] {
    let Rgba(r, g, b, _) = self::score(score);
    [r, g, b]
}

/// The colour of a trajectory score: red at 0, yellow at 0.5, green at 1 (clamped to 0..1).
pub(crate) fn score(score: f32) -> Rgba {
    const RED: [f32; 3] = [232.0, 48.0, 40.0];
    const YELLOW: [f32; 3] = [245.0, 215.0, 40.0];
    const GREEN: [f32; 3] = [40.0, 215.0, 72.0];
    let s = score.clamp(0.0, 1.0);
    let (a, b, t) = if s < 0.5 {
        (RED, YELLOW, s * 2.0)
    } else {
        (YELLOW, GREEN, s * 2.0 - 1.0)
    };
    let mix = |i: usize| (a[i] + (b[i] - a[i]) * t).round() as u8;
    Rgba::rgb(mix(0), mix(1), mix(2))
}
