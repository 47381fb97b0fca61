//! The request for a replan (paper 6.2). This is the one place a replan is built: the replan
//! service (`runtime`, behind the C ABI) and the CLI, benches and tests all go through
//! [`PlanRequest::replan`].

use super::output::Plan;
use super::params::PlanParams;
use super::pose::UserPose;
use super::request::{Creature, PlanError, PlanRequest, StoryStep};

/// The plan a replan continues from.
#[derive(Clone, Copy, Debug)]
pub struct PreviousPlan<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// The index in the full story of the plan's first waypoint (the actions that were done
    /// when it was planned).
    pub first_step: usize,
}

impl PlanRequest {
    /// The request for a replan after the user moved (paper 6.2): the steps of `story` from
    /// `actions_done` on, the creature continuing from `creature` (`None`: the path starts at
    /// the first remaining waypoint).
    ///
    /// Each remaining step warm-starts from the previous plan's place for the same story index,
    /// but only where the previous plan has that index and its step there is the same (action,
    /// fixed position and placement); other steps start cold. A story with every action done
    /// is [`PlanError::Invalid`]. Plan the request with [`plan_with`](super::plan_with).
    pub fn replan(
        previous: Option<PreviousPlan>,
        story: &[StoryStep],
        actions_done: usize,
        creature: Option<Creature>,
        viewers: Vec<UserPose>,
        params: PlanParams,
    ) -> Result<PlanRequest, PlanError> {
        let done = actions_done;
        if done >= story.len() {
            return Err(PlanError::Invalid(format!(
                "{done} of {} story actions are done: nothing to plan",
                story.len()
            )));
        }
        // A previous waypoint belongs to story step `first_step + w.step` (steps it dropped
        // have none), and warm-starts it only if that step is unchanged.
        let warm_start = (done..story.len())
            .map(|abs| {
                let prev = previous?;
                let (k, w) = prev
                    .plan
                    .waypoints
                    .iter()
                    .enumerate()
                    .find(|(_, w)| prev.first_step + w.step == abs)?;
                (prev.plan.story.get(k) == Some(&story[abs])).then_some(w.position)
            })
            .collect();
        // The place of the step done last, where the previous plan put it.
        let previous_place = previous.and_then(|prev| {
            let last = done.checked_sub(1)?;
            prev.plan
                .waypoints
                .iter()
                .find(|w| prev.first_step + w.step == last)
                .map(|w| w.position)
        });
        Ok(PlanRequest {
            viewers,
            story: story[done..].to_vec(),
            creature,
            warm_start,
            params,
            obstacles: Vec::new(),
            previous_place,
        })
    }
}

/// [`PlanRequest::replan`] for a previous plan of the whole (remaining) story: its first
/// `done` actions are dropped (`done` counts from the plan's first waypoint) and the creature
/// continues from `creature`.
pub fn replan_request(
    previous: &Plan,
    done: usize,
    creature: Creature,
    viewers: Vec<UserPose>,
    params: PlanParams,
) -> Result<PlanRequest, PlanError> {
    PlanRequest::replan(
        Some(PreviousPlan {
            plan: previous,
            first_step: 0,
        }),
        &previous.story,
        done,
        Some(creature),
        viewers,
        params,
    )
}
