//! Planner parameters with the paper's defaults (section 5), validated.

/// How the creature may move between waypoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum Mode {
    /// 3-D flight through flyable leaves with the modified A* (eq. 11).
    Flying,
    /// 2.5-D: along surface leaves only (a walking creature; paper 5.2).
    Surface,
    /// Plain shortest flight path, no user-centred costs: the paper's baseline.
    Traditional,
}

/// How visibility from several viewers combines (beyond the paper: its stated limitation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum ViewerCombine {
    /// A place counts as seen as well as the viewer who sees it best.
    Best,
    /// The mean over viewers.
    Mean,
}

/// What the planner does with a story action that has no place within `D_max` at least
/// [`PlanParams::min_compatibility`] suitable for it. Never silent: the plan says which.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub enum BelowFloor {
    /// Place the step among the places within
    /// [`BEST_AVAILABLE_MARGIN`](super::BEST_AVAILABLE_MARGIN) (0.05) of the best
    /// compatibility within `D_max`, and flag its waypoint
    /// ([`PlannedWaypoint::below_floor`](super::PlannedWaypoint::below_floor)). If the path
    /// reaches none of them, the step is planned without a floor (compatibility only as a
    /// weight, as in the paper), flagged too.
    BestAvailable,
    /// Leave the action out of the plan, listed in [`Plan::dropped`](super::Plan::dropped).
    Drop,
    /// Refuse the request ([`PlanError::NoCompatiblePlace`](super::PlanError::NoCompatiblePlace)).
    Fail,
}

/// Planner weights and settings. Defaults are the paper's (equation numbers refer to it), except
/// those marked "beyond the paper".
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct PlanParams {
    /// λ_way, weight of the waypoint cost in the total (eq. 4). Default 50.
    pub lambda_way: f32,
    /// λ_path, weight of the path cost in the total (eq. 4). Default 1.
    pub lambda_path: f32,
    /// λ_l, weight of location compatibility in the waypoint cost (eq. 5, 7). Default 0.9.
    pub lambda_l: f32,
    /// λ_vw, weight of waypoint visibility (eq. 5, 8). Default 0.1.
    pub lambda_vw: f32,
    /// λ_vp, weight of path visibility (eq. 6, 8). Default 0.7.
    pub lambda_vp: f32,
    /// λ_d, weight of path distance to the user (eq. 6, 9). Default 0.2.
    pub lambda_d: f32,
    /// λ_s, weight of path smoothness (eq. 6, 10). Default 0.1.
    pub lambda_s: f32,
    /// λ_g, weight of the cost so far in the A* priority (eq. 11). Default 0.8.
    pub lambda_g: f32,
    /// λ_h, weight of the heuristic cost to go (eq. 11). Default 0.2.
    pub lambda_h: f32,
    /// D_max, distance normaliser of the distance cost, metres (eq. 9). Default 250.
    pub d_max: f32,
    /// V_max, the visibility of a fully visible voxel: 8 corners × 1 + centre × 8 (eq. 8).
    /// Fixed by the sample pattern; validated to be 16.
    pub v_max: f32,
    /// Annealing stops when the best total cost improves by less than this share over a
    /// window of iterations (section 5.3). Default 0.03.
    pub convergence: f32,
    /// Probability of a local (translate) move; the rest are swaps (section 5.3). Default 0.9.
    pub local_move_probability: f32,
    /// Local move range at the start, metres. Default 60.
    pub move_range: f32,
    /// Share of `move_range` the range shrinks to as the temperature falls (section 5.3). Default 0.2.
    pub min_move_range_fraction: f32,
    /// Temperature multiplier per iteration. Default 0.93.
    pub cooling: f32,
    /// Iterations per convergence window. Default 12.
    pub window: u32,
    /// Hard cap on annealing iterations of one chain. Default 400.
    pub max_iterations: u32,
    /// Beyond the paper: independent annealing chains of a cold plan, each from one of the
    /// best distinct starts of a beam search over the story order; the best result wins. A
    /// replan runs its warm chain only. 1..=16. Default 4.
    pub chains: u32,
    /// Beyond the paper: a replan keeps each previous waypoint unless moving it lowers the
    /// total cost by more than this share of it, so stories do not jump while nothing
    /// relevant changed. 0 turns it off. Default 0.05.
    pub replan_hysteresis: f32,
    /// Beyond the paper: a story step with places at its compatibility floor that the user
    /// sees gets only those (the story stays in view where it can; steps whose places are
    /// all out of view still go out of view, with a look direction). Ignored by
    /// [`Mode::Traditional`]. Default true.
    pub keep_in_view: bool,
    /// Beyond the paper: degrees by which the view cone is widened on every side when
    /// pricing visibility, for apps that expect the user to turn their head. Waypoint
    /// visibility (and so the out-of-view flag) is then that of the widened view; the curve's
    /// metrics stay on the user's own view. In [0, 60]. Default 0 (the paper).
    pub view_margin_deg: f32,
    /// Beyond the paper: the least distance, metres, between the places of two consecutive
    /// story steps when at least one of them is free (two fixed places are the designer's
    /// choice). Without it a leaf that suits two actions takes both and the creature does
    /// the second without flying: the cost rewards a path of length zero. When the planner
    /// finds no start that keeps it (the places some step may take are all too close to its
    /// neighbour's), it is dropped for every pair of that plan. A replan keeps the first
    /// step this far from the place of the step done before it
    /// ([`PlanRequest::previous_place`](super::PlanRequest::previous_place)), not from the
    /// creature. 0 turns it off (the paper). Default 2.
    pub min_step_separation: f32,
    /// Path-search budget of one annealing proposal, in leaf expansions: a proposal whose
    /// paths take more is rejected as hopeless (the first plan's searches are not limited).
    /// Bounds replan time; 0 means no limit. Default 40 000.
    pub move_expansion_budget: u32,
    /// Movement mode. Default flying.
    pub mode: Mode,
    /// Seed of the annealer's random moves.
    pub seed: u64,
    /// Beyond the paper, off by default: a comfortable distance band `[near, far]` in metres
    /// with no distance cost inside it, instead of "closer is better" (paper §7).
    pub comfort_band: Option<(f32, f32)>,
    /// Beyond the paper, off by default: weight of a neck-comfort cost on how far above the
    /// horizon the user must look (paper §7: people tire of looking up).
    pub neck_weight: f32,
    /// Elevation above the horizon, degrees, below which looking up costs nothing.
    pub neck_free_deg: f32,
    /// How several viewers combine (only with more than one viewer).
    pub viewers: ViewerCombine,
    /// Deadline for one plan, milliseconds; `None` runs to convergence. On expiry the best
    /// plan so far is returned, flagged. Counted from the start of [`plan_with`](super::plan_with);
    /// a planner service ([`crate::runtime`]) counts it from the engine's request.
    pub deadline_ms: Option<f32>,
    /// Depth-map width in pixels used for visibility (height follows the aspect). Default 320.
    pub depth_map_width: u32,
    /// Beyond the paper: the least compatibility Z_a in [0, 1] a free waypoint may have. While
    /// some candidate within `D_max` reaches it, no waypoint is placed below it; a story step
    /// may override it ([`StoryStep::min_compatibility`](super::StoryStep::min_compatibility)).
    /// 0 turns the floor off (the paper: compatibility is only a weight). Default 0.5.
    pub min_compatibility: f32,
    /// Beyond the paper: what happens to an action with no candidate at the floor. Default
    /// best available.
    pub below_floor: BelowFloor,
}

impl Default for PlanParams {
    fn default() -> Self {
        PlanParams {
            lambda_way: 50.0,
            lambda_path: 1.0,
            lambda_l: 0.9,
            lambda_vw: 0.1,
            lambda_vp: 0.7,
            lambda_d: 0.2,
            lambda_s: 0.1,
            lambda_g: 0.8,
            lambda_h: 0.2,
            d_max: 250.0,
            v_max: 16.0,
            convergence: 0.03,
            local_move_probability: 0.9,
            move_range: 60.0,
            min_move_range_fraction: 0.2,
            cooling: 0.93,
            window: 12,
            max_iterations: 400,
            chains: 4,
            replan_hysteresis: 0.05,
            keep_in_view: true,
            view_margin_deg: 0.0,
            min_step_separation: 2.0,
            move_expansion_budget: 40_000,
            mode: Mode::Flying,
            seed: 1,
            comfort_band: None,
            neck_weight: 0.0,
            neck_free_deg: 15.0,
            viewers: ViewerCombine::Best,
            deadline_ms: None,
            depth_map_width: 320,
            min_compatibility: 0.5,
            below_floor: BelowFloor::BestAvailable,
        }
    }
}

/// A parameter that failed validation, with its name and value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("parameter {name} = {value}: {why}")]
pub struct ParamError {
    /// Field name.
    pub name: &'static str,
    /// The rejected value, printed.
    pub value: String,
    /// What is required.
    pub why: &'static str,
}

impl PlanParams {
    /// Checks every field: NaN, negative and out-of-range values are errors, never clamped.
    pub fn validate(&self) -> Result<(), ParamError> {
        let err = |name, value: f32, why| {
            Err(ParamError {
                name,
                value: value.to_string(),
                why,
            })
        };
        for (name, v) in [
            ("lambda_way", self.lambda_way),
            ("lambda_path", self.lambda_path),
            ("lambda_l", self.lambda_l),
            ("lambda_vw", self.lambda_vw),
            ("lambda_vp", self.lambda_vp),
            ("lambda_d", self.lambda_d),
            ("lambda_s", self.lambda_s),
            ("lambda_g", self.lambda_g),
            ("lambda_h", self.lambda_h),
            ("neck_weight", self.neck_weight),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return err(name, v, "must be a finite number ≥ 0");
            }
        }
        if self.lambda_g <= 0.0 {
            return err(
                "lambda_g",
                self.lambda_g,
                "must be > 0 (the search needs the cost so far)",
            );
        }
        if !(0.0..=1.0).contains(&self.min_compatibility) {
            return err(
                "min_compatibility",
                self.min_compatibility,
                "must be in [0, 1]",
            );
        }
        if !(self.d_max.is_finite() && self.d_max > 0.0) {
            return err("d_max", self.d_max, "must be a positive distance in metres");
        }
        if self.v_max != 16.0 {
            return err(
                "v_max",
                self.v_max,
                "must be 16 (8 corners × 1 + centre × 8, eq. 8)",
            );
        }
        if !(self.convergence.is_finite() && self.convergence > 0.0 && self.convergence < 1.0) {
            return err("convergence", self.convergence, "must be in (0, 1)");
        }
        if !(0.0..=1.0).contains(&self.local_move_probability) {
            return err(
                "local_move_probability",
                self.local_move_probability,
                "must be in [0, 1]",
            );
        }
        if !(self.move_range.is_finite() && self.move_range > 0.0) {
            return err(
                "move_range",
                self.move_range,
                "must be a positive distance in metres",
            );
        }
        if !(self.min_move_range_fraction > 0.0 && self.min_move_range_fraction <= 1.0) {
            return err(
                "min_move_range_fraction",
                self.min_move_range_fraction,
                "must be in (0, 1]",
            );
        }
        if !(self.cooling > 0.0 && self.cooling < 1.0) {
            return err("cooling", self.cooling, "must be in (0, 1)");
        }
        if self.window == 0 {
            return err("window", 0.0, "must be ≥ 1");
        }
        if self.max_iterations > 100_000 {
            return err(
                "max_iterations",
                self.max_iterations as f32,
                "must be ≤ 100000",
            );
        }
        if !(1..=16).contains(&self.chains) {
            return err("chains", self.chains as f32, "must be in 1..=16");
        }
        if !(self.replan_hysteresis.is_finite() && (0.0..=1.0).contains(&self.replan_hysteresis)) {
            return err(
                "replan_hysteresis",
                self.replan_hysteresis,
                "must be a share in [0, 1]",
            );
        }
        if !(self.view_margin_deg.is_finite() && (0.0..=60.0).contains(&self.view_margin_deg)) {
            return err(
                "view_margin_deg",
                self.view_margin_deg,
                "must be in [0, 60] degrees",
            );
        }
        if !(self.min_step_separation.is_finite()
            && (0.0..=50.0).contains(&self.min_step_separation))
        {
            return err(
                "min_step_separation",
                self.min_step_separation,
                "must be in [0, 50] metres",
            );
        }
        if let Some((a, b)) = self.comfort_band
            && !(a.is_finite() && b.is_finite() && a >= 0.0 && b > a)
        {
            return err("comfort_band", a, "must be finite with 0 ≤ near < far");
        }
        if !(self.neck_free_deg.is_finite() && (0.0..90.0).contains(&self.neck_free_deg)) {
            return err(
                "neck_free_deg",
                self.neck_free_deg,
                "must be in [0, 90) degrees",
            );
        }
        if let Some(d) = self.deadline_ms
            && !(d.is_finite() && d > 0.0)
        {
            return err(
                "deadline_ms",
                d,
                "must be a positive number of milliseconds",
            );
        }
        if !(16..=4096).contains(&self.depth_map_width) {
            return err(
                "depth_map_width",
                self.depth_map_width as f32,
                "must be in 16..=4096 pixels",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_and_valid() {
        let p = PlanParams::default();
        assert_eq!(
            (p.lambda_way, p.lambda_path, p.lambda_l, p.lambda_vw),
            (50.0, 1.0, 0.9, 0.1)
        );
        assert_eq!(
            (p.lambda_vp, p.lambda_d, p.lambda_s, p.lambda_g, p.lambda_h),
            (0.7, 0.2, 0.1, 0.8, 0.2)
        );
        assert_eq!((p.d_max, p.v_max, p.convergence), (250.0, 16.0, 0.03));
        assert_eq!(
            (p.local_move_probability, p.min_move_range_fraction),
            (0.9, 0.2)
        );
        p.validate().unwrap();
    }

    #[test]
    fn nan_negative_and_out_of_range_values_are_errors() {
        let bad = [
            PlanParams {
                lambda_vp: f32::NAN,
                ..Default::default()
            },
            PlanParams {
                lambda_d: -0.1,
                ..Default::default()
            },
            PlanParams {
                d_max: 0.0,
                ..Default::default()
            },
            PlanParams {
                convergence: 1.5,
                ..Default::default()
            },
            PlanParams {
                local_move_probability: 1.1,
                ..Default::default()
            },
            PlanParams {
                v_max: 9.0,
                ..Default::default()
            },
            PlanParams {
                comfort_band: Some((10.0, 5.0)),
                ..Default::default()
            },
            PlanParams {
                deadline_ms: Some(f32::INFINITY),
                ..Default::default()
            },
        ];
        let names = [
            "lambda_vp",
            "lambda_d",
            "d_max",
            "convergence",
            "local_move_probability",
            "v_max",
            "comfort_band",
            "deadline_ms",
        ];
        for (p, n) in bad.iter().zip(names) {
            assert_eq!(p.validate().unwrap_err().name, n);
        }
    }
}
