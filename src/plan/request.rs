//! What a plan is asked for: the story, the viewers, the creature, and why a request is refused.

use super::params::{ParamError, PlanParams};
use super::pose::UserPose;
use glam::Vec3;

/// Longest story one plan accepts.
pub const MAX_STORY: usize = 64;
/// Most viewers one plan accepts.
pub const MAX_VIEWERS: usize = 16;

/// Where an action may take place.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum Placement {
    /// On surface leaves (ground, roofs, water): flying creatures perform actions on surfaces.
    Surface,
    /// In any flyable leaf (an action in mid-air).
    Air,
}

/// One story action.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct StoryStep {
    /// Action name, one of the scene's actions.
    pub action: String,
    /// A designer-fixed position (paper 6.3), metres; never moves.
    pub fixed: Option<Vec3>,
    /// Where the annealer may put it.
    pub placement: Placement,
    /// This step's compatibility floor in [0, 1], instead of
    /// [`PlanParams::min_compatibility`](super::PlanParams::min_compatibility).
    pub min_compatibility: Option<f32>,
}

impl StoryStep {
    /// A free surface action.
    pub fn new(action: &str) -> Self {
        StoryStep {
            action: action.to_string(),
            fixed: None,
            placement: Placement::Surface,
            min_compatibility: None,
        }
    }
    /// A fixed action at `p`.
    pub fn fixed(action: &str, p: Vec3) -> Self {
        StoryStep {
            action: action.to_string(),
            fixed: Some(p),
            placement: Placement::Surface,
            min_compatibility: None,
        }
    }
}

/// The creature's current state (for replans, paper 6.2).
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Creature {
    /// Position, metres.
    pub position: Vec3,
    /// Direction of flight (any length; zero for none).
    pub heading: Vec3,
}

/// Everything a plan needs besides the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    /// Viewers; the first is the user the metrics refer to.
    pub viewers: Vec<UserPose>,
    /// The story.
    pub story: Vec<StoryStep>,
    /// Where the creature is now; `None` starts the path at the first waypoint.
    pub creature: Option<Creature>,
    /// Previous waypoint positions per story step, to warm-start from.
    pub warm_start: Vec<Option<Vec3>>,
    /// Weights and settings.
    pub params: PlanParams,
    /// Moving obstacles now (scene frame): leaves within the clearance of one are not flown
    /// through, landed on or chosen as places.
    pub obstacles: Vec<crate::scene::obstacle::Obstacle>,
    /// Where the story step done just before this request's first step happened (a replan
    /// after an action; [`PlanRequest::replan`] sets it), metres: a free first step keeps
    /// [`PlanParams::min_step_separation`] from it, as from any previous step.
    pub previous_place: Option<Vec3>,
}

impl PlanRequest {
    /// A request for one viewer with default parameters.
    pub fn new(pose: UserPose, story: Vec<StoryStep>) -> Self {
        PlanRequest {
            viewers: vec![pose],
            story,
            creature: None,
            warm_start: Vec::new(),
            params: PlanParams::default(),
            obstacles: Vec::new(),
            previous_place: None,
        }
    }
}

/// How an error names the step at fault: "story step 2 (swim)", or "the creature" for the
/// creature's own position ([`PlanError::BadPosition`]'s `usize::MAX`).
fn step_name(step: usize, action: &str) -> String {
    if step == usize::MAX {
        "the creature".into()
    } else {
        format!("story step {step} ({action})")
    }
}

/// Why no plan came out.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// A parameter is out of range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// A pose or the request is malformed.
    #[error("invalid request: {0}")]
    Invalid(String),
    /// The story names an action the scene has no compatibility for.
    #[error("story step {step}: unknown action {action:?} (the scene has {known})")]
    UnknownAction {
        /// Step index.
        step: usize,
        /// The name.
        action: String,
        /// The scene's actions, comma-separated.
        known: String,
    },
    /// A fixed position or the creature is not in free space.
    #[error("{}: position {position} is {why}", step_name(*step, action))]
    BadPosition {
        /// Step index (the creature is reported as step `usize::MAX`).
        step: usize,
        /// Action name.
        action: String,
        /// The position.
        position: Vec3,
        /// What is wrong.
        why: &'static str,
    },
    /// No place for an action within reach.
    #[error("story step {step} ({action}): no candidate place within {d_max} m of the user")]
    NoCandidates {
        /// Step index.
        step: usize,
        /// Action name.
        action: String,
        /// The distance limit used.
        d_max: f32,
    },
    /// No candidate within `D_max` reaches the step's compatibility floor and the parameters
    /// say to fail ([`BelowFloor::Fail`](super::params::BelowFloor::Fail)).
    #[error(
        "story step {step} ({action}): no place within {d_max} m has compatibility ≥ {floor} (the best is {best:.2})"
    )]
    NoCompatiblePlace {
        /// Step index.
        step: usize,
        /// Action name.
        action: String,
        /// The floor asked for.
        floor: f32,
        /// The best compatibility within reach.
        best: f32,
        /// The distance limit used.
        d_max: f32,
    },
    /// No path reaches a waypoint.
    #[error(
        "story step {step} ({action}): no path reaches any place for it from the previous waypoint"
    )]
    Unreachable {
        /// Step index.
        step: usize,
        /// Action name.
        action: String,
    },
    /// The cancel flag was raised.
    #[error("cancelled")]
    Cancelled,
}
