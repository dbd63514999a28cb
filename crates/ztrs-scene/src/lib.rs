//! The scene layer: everything a planner, the metric and the renderer need at one decision time t0.
//!
//! A [`Scene`] is one sample: the map around the ego ([`Map`]: typed polygons, lanes with their graph,
//! stop lines), the [`Route`], the [`Ego`] (vehicle parameters, state at t0, 2 Hz history, the recorded
//! future if there is one, a [`DrivingCommand`]), the other road users ([`Agent`], 41 frames at 10 Hz over
//! the 4 s horizon) and the traffic-light states of the lane connectors ([`TrafficLight`]).
//! A [`Recording`] is a whole source of recorded traffic (map, every object's 10 Hz track, light
//! timelines); a scene of recorded traffic is a window cut from it for one ego and t0 ([`SceneKey`],
//! [`Recording::cut`]).
//! A [`Dataset`] is an ordered collection of samples with stable string ids, each with the same ego's
//! sample 0.5 s earlier (EC and EPO's consistency term compare consecutive frames); it is stored in one
//! versioned binary file ([`Dataset::save`], [`Dataset::load`]) that holds each recording once and the
//! keys of its samples, and cuts the scenes on load; samples that are snapshots by nature (conformance
//! cases) are stored whole.
//!
//! Conventions (shared/specs/epdms.md section 0): metres, seconds, radians; one global Cartesian frame per
//! scene; ego poses are **rear-axle** poses; ego velocity and acceleration are body-frame values; agent
//! poses are box centres and agent velocities are global-frame vectors. Box corners are ordered
//! front-left, rear-left, rear-right, front-right ([`box_corners`]).
//!
//! [`PolylineFrame`], [`boxes_overlap`] and [`DrivableArea`] are the spatial queries that placement and
//! driving checks share.
//!
//! [`PastAgents`] are a sample's agent boxes 0.5 s and 1.0 s before its t0 (or its previous frame's),
//! read from the recording it was cut from: the past every sensor's motion comes from;
//! [`scene_before`] is a scene as it was then, for a sensor that stacks the earlier view.
//!
//! [`files`] holds the file helpers every layer shares (gzip-aware reading, the sorted walk of input
//! folders, typed JSON and TOML documents, and [`files::Config`]: a config file read and checked in one
//! call, [`files::read_config`]); [`progress`] is how long jobs report what they do; [`stats`]
//! the quantile of a sample.
//!
//! [`Dataset::write_ids`] and [`Dataset::digest`] ([`DatasetDigest`]) are what `show-scene --list`
//! and `--digest` print.
//!
//! [`synthetic`] builds a small scene in code for the tests of the crates above.
//!
//! What this crate does not do: parse source formats (that is `ztrs-import`), score anything (that is
//! `ztrs-epdms`) or draw (that is `ztrs-viz`). It depends on no other workspace crate.

mod dataset;
mod error;
pub mod files;
mod geometry;
mod listing;
mod past;
pub mod progress;
mod recording;
pub mod rng;
mod scene;
mod spatial;
pub mod stats;
pub mod synthetic;

pub use dataset::{
    CutRecording, DATASET_FORMAT_VERSION, DATASET_MAGIC, Dataset, DatasetEntry, EntryOrigin, Frame,
    write_atomically,
};
pub use error::{Error, OutputIsInput, Result, error_chain};
pub use geometry::{
    Point, Pose, box_centre, box_corners, box_heading, normalize_angle, polyline_length,
    principal_value,
};
pub use listing::DatasetDigest;
pub use past::{PastAgents, PastBox, scene_before};
pub use progress::{Progress, Silent, Task};
pub use recording::{
    CutSettings, EgoAlignment, FrameKey, HISTORY_TICKS, HORIZON_TICKS, LightTimeline, ObjectState,
    PREVIOUS_TICKS, RecordedObject, Recording, RecordingEdit, RecordingSource, RouteKey, SceneKey,
    TICK_S,
};
pub use scene::{
    Agent, AgentClass, AgentState, DrivingCommand, Ego, EgoState, FRAME_DT_S, Lane, LightState,
    MAX_ABS_ANGLE_RAD, MAX_ABS_POSITION_M, MAX_ABS_RATE, MAX_ABS_TIME_S, MAX_SIZE_M, Map, MapLayer,
    MapPolygon, NUM_FRAMES, Route, Scene, SceneSource, StopLine, TimedEgoState, TrafficLight,
    TurnDirection, VehicleParameters,
};
pub use spatial::{DrivableArea, PolylineFrame, boxes_overlap, vehicle_box};

#[cfg(test)]
mod recording_tests;
#[cfg(test)]
mod tests;
