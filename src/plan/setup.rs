//! The first step of a plan: the request checked and resolved against the scene (action
//! indices, fixed leaves, the creature's leaf), the candidate places per placement kind, and
//! the warm-start leaves.

use super::anneal::{Candidates, Slot};
use super::cost::CostField;
use super::params::Mode;
use super::prepared::{self, Prepared};
use super::request::{Creature, MAX_STORY, MAX_VIEWERS, Placement, PlanError, PlanRequest};
use crate::scene::{LeafId, Scene};
use glam::Vec3;

/// One story step resolved against the scene.
#[derive(Clone, Copy, Debug)]
pub(super) struct ResolvedStep {
    /// Action index into the scene's actions.
    pub action: usize,
    /// The designer-fixed leaf, if any.
    pub fixed: Option<LeafId>,
}

/// Refuses bad parameters, viewer counts, viewer poses and story lengths.
pub(super) fn validate(req: &PlanRequest) -> Result<(), PlanError> {
    req.params.validate()?;
    if req.viewers.is_empty() || req.viewers.len() > MAX_VIEWERS {
        return Err(PlanError::Invalid(format!(
            "{} viewers; 1..={MAX_VIEWERS} required",
            req.viewers.len()
        )));
    }
    for v in &req.viewers {
        v.validate().map_err(PlanError::Invalid)?;
    }
    if req.story.is_empty() || req.story.len() > MAX_STORY {
        return Err(PlanError::Invalid(format!(
            "story of {} steps; 1..={MAX_STORY} required",
            req.story.len()
        )));
    }
    Ok(())
}

/// Each step's action index and fixed leaf; unknown actions and fixed positions outside the
/// scene or inside geometry are refused.
pub(super) fn resolve_story(
    scene: &Scene,
    req: &PlanRequest,
) -> Result<Vec<ResolvedStep>, PlanError> {
    let o = scene.octree();
    let mut steps = Vec::with_capacity(req.story.len());
    for (i, s) in req.story.iter().enumerate() {
        let action = scene
            .action_index(&s.action)
            .ok_or_else(|| PlanError::UnknownAction {
                step: i,
                action: s.action.clone(),
                known: scene.actions().join(", "),
            })?;
        let fixed = match s.fixed {
            None => None,
            Some(pos) => {
                let bad = |why| PlanError::BadPosition {
                    step: i,
                    action: s.action.clone(),
                    position: pos,
                    why,
                };
                let leaf = o.locate(pos).ok_or(bad("outside the scene"))?;
                if o.is_solid(leaf) {
                    return Err(bad("inside geometry"));
                }
                Some(leaf)
            }
        };
        steps.push(ResolvedStep { action, fixed });
    }
    Ok(steps)
}

/// The creature's leaf and unit heading (zero for none), if it is somewhere.
pub(super) fn creature_start(
    scene: &Scene,
    creature: Option<Creature>,
) -> Result<Option<(LeafId, Vec3)>, PlanError> {
    let Some(c) = creature else { return Ok(None) };
    let o = scene.octree();
    let bad = |why| PlanError::BadPosition {
        step: usize::MAX,
        action: "creature".into(),
        position: c.position,
        why,
    };
    if !c.position.is_finite() || !c.heading.is_finite() {
        return Err(bad("not finite"));
    }
    let leaf = o.locate(c.position).ok_or(bad("outside the scene"))?;
    if o.is_solid(leaf) {
        return Err(bad("inside geometry"));
    }
    Ok(Some((leaf, c.heading.normalize_or_zero())))
}

/// The annealer's slots and candidate sets: one set per placement kind, within `D_max` of the
/// user. A free step with no candidate is refused.
pub(super) fn candidate_slots<'p>(
    field: &CostField,
    prepared: &'p Prepared,
    req: &PlanRequest,
    steps: &[ResolvedStep],
) -> Result<(Vec<Slot>, Vec<Candidates<'p>>), PlanError> {
    let p = &req.params;
    let mut kinds: Vec<Placement> = Vec::new();
    let mut slot_list = Vec::with_capacity(steps.len());
    let mut cand_sets = Vec::new();
    for (i, step) in steps.iter().enumerate() {
        // A walking creature performs every action on a surface.
        let placement = if p.mode == Mode::Surface {
            Placement::Surface
        } else {
            req.story[i].placement
        };
        let idx = match kinds.iter().position(|k| *k == placement) {
            Some(k) => k,
            None => {
                let (list, grid) = match placement {
                    Placement::Surface => (&prepared.surface, &prepared.surface_grid),
                    Placement::Air => (&prepared.air, &prepared.air_grid),
                };
                let centers = match placement {
                    Placement::Surface => &prepared.surface_centers,
                    Placement::Air => &prepared.air_centers,
                };
                cand_sets.push(Candidates::new(field, list, centers, grid));
                kinds.push(placement);
                kinds.len() - 1
            }
        };
        if step.fixed.is_none() && cand_sets[idx].all.is_empty() {
            return Err(PlanError::NoCandidates {
                step: i,
                action: req.story[i].action.clone(),
                d_max: p.d_max,
            });
        }
        slot_list.push(Slot {
            action: step.action,
            fixed: step.fixed,
            candidates: idx,
        });
    }
    Ok((slot_list, cand_sets))
}

/// The leaves of the request's warm-start positions, where they are flyable or landing leaves.
pub(super) fn warm_leaves(scene: &Scene, req: &PlanRequest) -> Vec<Option<LeafId>> {
    let o = scene.octree();
    (0..req.story.len())
        .map(|i| {
            req.warm_start
                .get(i)
                .copied()
                .flatten()
                .and_then(|w| o.locate(w))
                .filter(|&l| o.is_flyable(l) || prepared::is_landing(scene, l))
        })
        .collect()
}
