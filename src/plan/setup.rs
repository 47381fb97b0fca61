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
    for (i, s) in req.story.iter().enumerate() {
        if let Some(z) = s.min_compatibility
            && !(0.0..=1.0).contains(&z)
        {
            return Err(PlanError::Invalid(format!(
                "story step {i} ({}): min_compatibility {z} is not in [0, 1]",
                s.action
            )));
        }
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

/// The annealer's slots, their candidate sets, and per slot whether its floor was out of reach.
pub(super) type SlotSets<'p> = (Vec<Slot>, Vec<Candidates<'p>>, Vec<bool>);

/// The compatibility floor of story step `i`: its own, else the parameters'.
pub(super) fn floor_of(req: &PlanRequest, i: usize) -> f32 {
    req.story[i]
        .min_compatibility
        .unwrap_or(req.params.min_compatibility)
}

/// The placement a step's candidates come from: a walking creature acts on surfaces.
fn placement_of(req: &PlanRequest, i: usize) -> Placement {
    if req.params.mode == Mode::Surface {
        Placement::Surface
    } else {
        req.story[i].placement
    }
}

/// A placement's candidate leaves, their centres, their boxes and their spatial grid.
type PlaceLists<'p> = (
    &'p [LeafId],
    &'p [Vec3],
    &'p prepared::Reach,
    &'p std::collections::HashMap<(i32, i32), Vec<LeafId>>,
);

fn place_lists(prepared: &Prepared, placement: Placement) -> PlaceLists<'_> {
    match placement {
        Placement::Surface => (
            &prepared.surface,
            &prepared.surface_centers,
            &prepared.surface_reach,
            &prepared.surface_grid,
        ),
        Placement::Air => (
            &prepared.air,
            &prepared.air_centers,
            &prepared.air_reach,
            &prepared.air_grid,
        ),
    }
}

/// How far below the best compatibility within reach a step whose floor no place reaches may
/// be placed ([`BelowFloor::BestAvailable`](super::BelowFloor::BestAvailable)): a little room,
/// so the best place is not one leaf the user cannot see, but no lawn for a swim when a
/// muddy bank is there.
pub const BEST_AVAILABLE_MARGIN: f32 = 0.05;

/// Whether step `i`'s floor is reached by some candidate (`None`: no floor applies), from
/// [`best_within_reach`].
pub(super) fn floor_reached(req: &PlanRequest, best: &[Option<f32>], i: usize) -> Option<bool> {
    best[i].map(|b| b >= floor_of(req, i))
}

/// Per free step, the best compatibility for its action among its placement's candidates
/// within `D_max` of the first viewer (`None` for fixed steps, steps without a floor, and
/// steps with no candidate at all, which `candidate_slots` refuses).
pub(super) fn best_within_reach(
    scene: &Scene,
    prepared: &Prepared,
    req: &PlanRequest,
    steps: &[ResolvedStep],
) -> Vec<Option<f32>> {
    let eye = req.viewers[0].eye;
    steps
        .iter()
        .enumerate()
        .map(|(i, step)| {
            if step.fixed.is_some() || floor_of(req, i) <= 0.0 {
                return None;
            }
            let (list, centers, reach, _) = place_lists(prepared, placement_of(req, i));
            reach
                .within(list, centers, eye, req.params.d_max)
                .map(|(l, _)| scene.compatibility(l, step.action))
                .reduce(f32::max)
        })
        .collect()
}

/// The annealer's slots and candidate sets: one set per placement kind and floor, within
/// `D_max` of the user. A step whose floor some candidate reaches gets only candidates at the
/// floor; one whose floor none reaches gets those within [`BEST_AVAILABLE_MARGIN`] of the best
/// compatibility there is, and is flagged (the second vector). A free step with no candidate
/// is refused.
pub(super) fn candidate_slots<'p>(
    field: &mut CostField,
    prepared: &'p Prepared,
    req: &PlanRequest,
    steps: &[ResolvedStep],
    best: &[Option<f32>],
) -> Result<SlotSets<'p>, PlanError> {
    let p = &req.params;
    type Kind = (Placement, Option<(usize, u32)>);
    let mut kinds: Vec<(Kind, Option<(usize, f32)>)> = Vec::new();
    let mut slot_list = Vec::with_capacity(steps.len());
    let mut below_floor = Vec::with_capacity(steps.len());
    for (i, step) in steps.iter().enumerate() {
        let placement = placement_of(req, i);
        let reached = floor_reached(req, best, i);
        let filter = match (reached, best[i]) {
            (Some(true), _) => Some((step.action, floor_of(req, i))),
            (Some(false), Some(b)) if b > BEST_AVAILABLE_MARGIN => {
                Some((step.action, b - BEST_AVAILABLE_MARGIN))
            }
            _ => None,
        };
        below_floor.push(reached == Some(false));
        let kind = (placement, filter.map(|(a, z)| (a, z.to_bits())));
        let idx = kinds.iter().position(|k| k.0 == kind).unwrap_or_else(|| {
            kinds.push((kind, filter));
            kinds.len() - 1
        });
        slot_list.push(Slot {
            action: step.action,
            fixed: step.fixed,
            candidates: idx,
        });
    }
    // The sets of one placement in one pass over its places within D_max.
    let eye = req.viewers[0].eye;
    let mut sets: Vec<Option<Candidates<'p>>> = kinds.iter().map(|_| None).collect();
    for placement in [Placement::Surface, Placement::Air] {
        let mine: Vec<usize> = (0..kinds.len())
            .filter(|&k| kinds[k].0.0 == placement)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let (list, centers, reach, grid) = place_lists(prepared, placement);
        let floors: Vec<Option<(usize, f32)>> = mine.iter().map(|&k| kinds[k].1).collect();
        let built = Candidates::new_per_floor(
            field,
            reach.within(list, centers, eye, p.d_max),
            grid,
            &floors,
            // The baseline ignores the user altogether.
            p.keep_in_view && p.mode != Mode::Traditional,
        );
        for (&k, c) in mine.iter().zip(built) {
            sets[k] = Some(c);
        }
    }
    let cand_sets: Vec<Candidates<'p>> = sets
        .into_iter()
        .map(|c| c.expect("every kind is of one placement"))
        .collect();
    for (i, (step, slot)) in steps.iter().zip(&slot_list).enumerate() {
        if step.fixed.is_none() && cand_sets[slot.candidates].all.is_empty() {
            return Err(PlanError::NoCandidates {
                step: i,
                action: req.story[i].action.clone(),
                d_max: p.d_max,
            });
        }
    }
    Ok((slot_list, cand_sets, below_floor))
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
