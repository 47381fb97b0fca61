//! The replan service (docs/ARCHITECTURE.md §3): one worker thread per planner, a latest-request-wins
//! mailbox, non-blocking polls. Nothing here knows about C.

use crate::plan::handover::{self, Join};
use crate::plan::{
    Creature, Plan, PlanError, PlanParams, PlanRequest, Prepared, PreviousPlan, StoryStep,
    UserPose, plan_with,
};
use crate::scene::Scene;
use parking_lot::{Condvar, Mutex};
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A scene shared by planners, with the planner's per-scene data built on first use.
pub struct SharedScene {
    /// The immutable scene.
    pub scene: Scene,
    prepared: OnceLock<Prepared>,
}

impl SharedScene {
    /// Wraps a scene for sharing (`Arc<SharedScene>`).
    pub fn new(scene: Scene) -> Arc<SharedScene> {
        Arc::new(SharedScene {
            scene,
            prepared: OnceLock::new(),
        })
    }
    /// Candidate lists, leaf centres and triangle tiles (built once, on first call).
    pub fn prepared(&self) -> &Prepared {
        self.prepared.get_or_init(|| Prepared::new(&self.scene))
    }
}

/// Identifies one request; never 0; increasing per planner.
pub type Ticket = u64;

/// Where a request is.
#[derive(Clone, Debug, PartialEq)]
pub enum JobState {
    /// Waiting for the worker.
    Pending,
    /// Being planned.
    Running,
    /// Finished with a plan.
    Done(Arc<Plan>),
    /// Finished without a plan.
    Failed(JobError),
    /// Cancelled, or superseded by a newer request.
    Cancelled,
}

impl JobState {
    /// `true` for Done, Failed and Cancelled.
    pub fn is_final(&self) -> bool {
        matches!(
            self,
            JobState::Done(_) | JobState::Failed(_) | JobState::Cancelled
        )
    }
}

/// Why a job failed.
#[derive(Clone, Debug, PartialEq)]
pub enum JobError {
    /// The planner refused the request.
    Plan(PlanError),
    /// The worker panicked; the message is the panic's.
    Panic(String),
}

impl std::fmt::Display for JobError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            JobError::Plan(e) => write!(f, "{e}"),
            JobError::Panic(m) => write!(f, "the planner worker panicked: {m}"),
        }
    }
}

/// What one request asks for: the user now and, if it is flying, the creature now.
#[derive(Clone, Debug)]
pub struct ReplanInput {
    /// Viewers (the first is the user).
    pub viewers: Vec<UserPose>,
    /// The creature's state; `None` plans from the first waypoint. Not used with a
    /// [`handover`](Self::handover).
    pub creature: Option<Creature>,
    /// Actions of the story already performed: the plan covers `story[actions_done..]`.
    pub actions_done: usize,
    /// The curve the creature is flying and its speed on it: the result then joins that curve
    /// where the creature will be a lead time after the request ([`Handover`]).
    pub handover: Option<Handover>,
}

/// How the creature flies on while its replan is planned (latency-aware handover,
/// [`crate::plan::handover`]). The job plans from the point `speed × lead` metres further
/// along `flying`'s curve, and its result's curve is `flying`'s from `at_length` to that point,
/// then the new plan (same position and tangent direction at the join). An engine taking the
/// result within the lead resumes on its first part, at
/// [`Bezier::nearest_length`](crate::plan::bezier::Bezier::nearest_length) of the creature.
#[derive(Clone, Debug)]
pub struct Handover {
    /// The plan whose curve the creature is flying (a finished result).
    pub flying: Arc<Plan>,
    /// Where the creature is on that curve at the request: arc length from its start, metres
    /// (clamped to the curve).
    pub at_length: f32,
    /// Its speed along the curve, metres per second (0 = hovering: no lead).
    pub speed: f32,
    /// How long after the request the result joins, milliseconds (≥ 0); `None` for this
    /// planner's [`ReplanService::auto_lead_ms`].
    pub lead_ms: Option<f32>,
}

/// The lead before any result has been measured, milliseconds (a little above a typical
/// replan's latency on a HoloLens-class device).
pub const DEFAULT_LEAD_MS: f32 = 300.0;
/// Finished requests whose latency the automatic lead looks at.
const LATENCY_WINDOW: usize = 8;

/// The automatic lead from the latencies (request to finished result, milliseconds) of recent
/// requests: 1.25 × the slowest plus 34 ms (two 60 Hz frames until the engine polls), within
/// [50, 2000] ms; [`DEFAULT_LEAD_MS`] while there are none.
pub fn auto_lead_ms(recent: &[f32]) -> f32 {
    let slowest = recent.iter().copied().fold(f32::NAN, f32::max);
    if slowest.is_nan() {
        DEFAULT_LEAD_MS
    } else {
        (1.25 * slowest + 34.0).clamp(50.0, 2000.0)
    }
}

/// Finished outcomes kept for polling, newest last.
const KEEP_RESULTS: usize = 16;

struct Job {
    ticket: Ticket,
    input: ReplanInput,
    /// The handover's lead, milliseconds (resolved when the request was made).
    lead_ms: f32,
    /// When the request was made.
    requested: Instant,
    story: Arc<Vec<StoryStep>>,
    params: Arc<PlanParams>,
    cancel: Arc<AtomicBool>,
}

struct Inner {
    next: Ticket,
    pending: Option<Job>,
    running: Option<(Ticket, Arc<AtomicBool>)>,
    finished: VecDeque<(Ticket, JobState)>,
    /// The last plan and the story index its first waypoint had, for warm starts.
    previous: Option<(Arc<Plan>, usize)>,
    /// Request-to-result times of the last finished plans, milliseconds, newest last.
    latencies: VecDeque<f32>,
    shutdown: bool,
}

struct Shared {
    inner: Mutex<Inner>,
    work: Condvar,
    done: Condvar,
}

/// Why a ticket cannot be answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TicketError {
    /// 0, or never issued by this planner.
    Invalid,
    /// Issued, but so long ago its outcome is no longer kept.
    Expired,
}

/// Optional observer of finished jobs (called on the worker thread).
pub type Observer = Arc<dyn Fn(Ticket, &JobState) + Send + Sync>;

/// A planner's background service: one worker thread.
pub struct ReplanService {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl ReplanService {
    /// Starts the worker thread for `scene`.
    pub fn new(
        scene: Arc<SharedScene>,
        observer: Option<Observer>,
    ) -> std::io::Result<ReplanService> {
        let shared = Arc::new(Shared {
            inner: Mutex::new(Inner {
                next: 1,
                pending: None,
                running: None,
                finished: VecDeque::new(),
                previous: None,
                latencies: VecDeque::new(),
                shutdown: false,
            }),
            work: Condvar::new(),
            done: Condvar::new(),
        });
        let s = shared.clone();
        let worker = std::thread::Builder::new()
            .name("dragonpath-planner".into())
            .spawn(move || worker(s, scene, observer))?;
        Ok(ReplanService {
            shared,
            worker: Some(worker),
        })
    }

    /// Queues a plan and returns at once. A newer request supersedes (cancels) any older one
    /// that has not finished. Story and parameters are shared, not copied: callers that
    /// change them pass new `Arc`s.
    pub fn request(
        &self,
        input: ReplanInput,
        story: Arc<Vec<StoryStep>>,
        params: Arc<PlanParams>,
    ) -> Ticket {
        let mut g = self.shared.inner.lock();
        let ticket = g.next;
        g.next += 1;
        let superseded = g.pending.take();
        if let Some(old) = &superseded {
            push_finished(&mut g, old.ticket, JobState::Cancelled);
        }
        if let Some((_, flag)) = &g.running {
            flag.store(true, Ordering::Relaxed);
        }
        let lead_ms = input
            .handover
            .as_ref()
            .and_then(|h| h.lead_ms)
            .unwrap_or_else(|| auto_lead_ms(g.latencies.make_contiguous()));
        g.pending = Some(Job {
            ticket,
            input,
            lead_ms,
            requested: Instant::now(),
            story,
            params,
            cancel: Arc::new(AtomicBool::new(false)),
        });
        drop(g);
        self.shared.work.notify_one();
        if superseded.is_some() {
            // Someone may be waiting on the request that just became final.
            self.shared.done.notify_all();
        }
        ticket
    }

    fn state_locked(g: &Inner, ticket: Ticket) -> Result<JobState, TicketError> {
        if ticket == 0 || ticket >= g.next {
            return Err(TicketError::Invalid);
        }
        if g.pending.as_ref().is_some_and(|j| j.ticket == ticket) {
            return Ok(JobState::Pending);
        }
        if g.running.as_ref().is_some_and(|r| r.0 == ticket) {
            return Ok(JobState::Running);
        }
        g.finished
            .iter()
            .rev()
            .find(|(t, _)| *t == ticket)
            .map(|(_, s)| s.clone())
            .ok_or(TicketError::Expired)
    }

    /// The lead a request without its own gets now ([`auto_lead_ms`] of the latest
    /// latencies), milliseconds.
    pub fn auto_lead_ms(&self) -> f32 {
        auto_lead_ms(self.shared.inner.lock().latencies.make_contiguous())
    }

    /// The state of a request; never blocks on planning (only on a short internal lock).
    pub fn poll(&self, ticket: Ticket) -> Result<JobState, TicketError> {
        Self::state_locked(&self.shared.inner.lock(), ticket)
    }

    /// Blocks until the request is final or `timeout` passes; returns its state then.
    pub fn wait(&self, ticket: Ticket, timeout: Duration) -> Result<JobState, TicketError> {
        let until = Instant::now() + timeout;
        let mut g = self.shared.inner.lock();
        loop {
            let s = Self::state_locked(&g, ticket)?;
            if s.is_final() || self.shared.done.wait_until(&mut g, until).timed_out() {
                return Self::state_locked(&g, ticket);
            }
        }
    }

    /// Cancels a request if it has not finished (a finished one is left as it is).
    pub fn cancel(&self, ticket: Ticket) -> Result<(), TicketError> {
        let mut g = self.shared.inner.lock();
        Self::state_locked(&g, ticket)?;
        if g.pending.as_ref().is_some_and(|j| j.ticket == ticket) {
            g.pending = None;
            push_finished(&mut g, ticket, JobState::Cancelled);
            drop(g);
            self.shared.done.notify_all();
        } else if let Some((t, flag)) = &g.running
            && *t == ticket
        {
            flag.store(true, Ordering::Relaxed);
        }
        Ok(())
    }
}

impl Drop for ReplanService {
    /// Cancels work in flight and joins the worker.
    fn drop(&mut self) {
        {
            let mut g = self.shared.inner.lock();
            g.shutdown = true;
            if let Some(j) = g.pending.take() {
                push_finished(&mut g, j.ticket, JobState::Cancelled);
            }
            if let Some((_, flag)) = &g.running {
                flag.store(true, Ordering::Relaxed);
            }
        }
        self.shared.work.notify_all();
        self.shared.done.notify_all();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}

fn push_finished(g: &mut Inner, ticket: Ticket, state: JobState) {
    g.finished.push_back((ticket, state));
    while g.finished.len() > KEEP_RESULTS {
        g.finished.pop_front();
    }
}

/// The message of a caught panic (its `&str` or `String` payload).
pub(crate) fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Where the job's result joins the curve the creature flies ([`Handover`]), if it has one.
fn job_join(job: &Job) -> Result<Option<Join>, PlanError> {
    let Some(h) = &job.input.handover else {
        return Ok(None);
    };
    let (s, v, lead) = (h.at_length, h.speed, job.lead_ms);
    if !(s.is_finite() && v.is_finite() && v >= 0.0 && lead.is_finite() && lead >= 0.0) {
        return Err(PlanError::Invalid(format!(
            "handover: arc length {s} m, speed {v} m/s and lead {lead} ms must be finite, speed and lead ≥ 0"
        )));
    }
    Ok(Some(handover::join(&h.flying.curve, s, v * lead / 1e3)))
}

/// The request of one job: the story from `actions_done` on, warm-started from the previous
/// plan's places for the same story steps ([`PlanRequest::replan`]); with a handover, from the
/// join point ([`job_join`]).
fn job_request(job: &Job, previous: Option<&(Arc<Plan>, usize)>) -> Result<PlanRequest, PlanError> {
    let creature = match job_join(job)? {
        Some(j) => Some(j.creature),
        None => job.input.creature,
    };
    PlanRequest::replan(
        previous.map(|(plan, first_step)| PreviousPlan {
            plan,
            first_step: *first_step,
        }),
        &job.story,
        job.input.actions_done,
        creature,
        job.input.viewers.clone(),
        (*job.params).clone(),
    )
}

/// Plans one job ([`job_request`]); with a handover, its curve starts with the flown curve up
/// to the join ([`handover::splice`]).
fn run_job(
    scene: &SharedScene,
    job: &Job,
    previous: Option<&(Arc<Plan>, usize)>,
) -> Result<Plan, PlanError> {
    #[cfg(any(test, feature = "test-hooks"))]
    if job.story.iter().any(|s| s.action == "__panic__") {
        panic!("forced test panic");
    }
    let req = job_request(job, previous)?;
    let mut plan = plan_with(&scene.scene, scene.prepared(), &req, Some(&job.cancel))?;
    if let (Some(h), Some(j)) = (&job.input.handover, job_join(job)?) {
        handover::splice(
            &mut plan,
            &h.flying.curve,
            &j,
            &scene.scene,
            &req.viewers[0],
        );
    }
    Ok(plan)
}

fn worker(shared: Arc<Shared>, scene: Arc<SharedScene>, observer: Option<Observer>) {
    loop {
        let (job, previous) = {
            let mut g = shared.inner.lock();
            loop {
                if g.shutdown {
                    return;
                }
                if let Some(j) = g.pending.take() {
                    g.running = Some((j.ticket, j.cancel.clone()));
                    break (j, g.previous.clone());
                }
                shared.work.wait(&mut g);
            }
        };
        // No lock is held while planning.
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            run_job(&scene, &job, previous.as_ref())
        }));
        let state = match outcome {
            Ok(Ok(p)) => JobState::Done(Arc::new(p)),
            Ok(Err(PlanError::Cancelled)) => JobState::Cancelled,
            Ok(Err(e)) => JobState::Failed(JobError::Plan(e)),
            Err(p) => JobState::Failed(JobError::Panic(panic_message(&*p))),
        };
        {
            let mut g = shared.inner.lock();
            g.running = None;
            if let JobState::Done(p) = &state {
                g.previous = Some((p.clone(), job.input.actions_done));
                g.latencies
                    .push_back(job.requested.elapsed().as_secs_f32() * 1e3);
                while g.latencies.len() > LATENCY_WINDOW {
                    g.latencies.pop_front();
                }
            }
            push_finished(&mut g, job.ticket, state.clone());
        }
        shared.done.notify_all();
        if let Some(o) = &observer {
            let _ =
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| o(job.ticket, &state)));
        }
    }
}

#[cfg(all(test, feature = "bake"))]
mod tests {
    use super::*;
    use crate::bake::procedural::{Preset, generate_with_layout};
    use crate::bake::{BakeParams, bake};
    use glam::Vec3;

    fn setup() -> (Arc<SharedScene>, UserPose) {
        let (soup, layout) = generate_with_layout(Preset::Small, 2);
        let s = bake(&soup, &BakeParams::default(), None).unwrap();
        let c = layout.lake_center;
        let eye = layout.eye_at(c.x + 30.0, c.y, crate::plan::pose::EYE_HEIGHT);
        (SharedScene::new(s), UserPose::looking(eye, 90.0, 0.0))
    }

    fn input(pose: UserPose) -> ReplanInput {
        ReplanInput {
            viewers: vec![pose],
            creature: None,
            actions_done: 0,
            handover: None,
        }
    }

    #[test]
    fn request_then_wait_gives_a_plan_and_a_newer_request_supersedes() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let story = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
        let a = svc.request(
            input(pose),
            Arc::new(story.clone()),
            Arc::new(PlanParams::default()),
        );
        let b = svc.request(
            input(pose),
            Arc::new(story.clone()),
            Arc::new(PlanParams::default()),
        );
        assert!(b > a);
        match svc.wait(b, Duration::from_secs(30)).unwrap() {
            JobState::Done(p) => assert_eq!(p.waypoints.len(), 3),
            other => panic!("{other:?}"),
        }
        // The older one was cancelled (superseded) or had already finished.
        assert!(matches!(
            svc.poll(a).unwrap(),
            JobState::Cancelled | JobState::Done(_)
        ));
        assert_eq!(svc.poll(0), Err(TicketError::Invalid));
        assert_eq!(svc.poll(999), Err(TicketError::Invalid));
    }

    #[test]
    fn a_worker_panic_fails_that_job_and_the_planner_stays_usable() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let t = svc.request(
            input(pose),
            Arc::new(vec![StoryStep::new("__panic__")]),
            Arc::new(PlanParams::default()),
        );
        match svc.wait(t, Duration::from_secs(30)).unwrap() {
            JobState::Failed(JobError::Panic(m)) => assert!(m.contains("forced test panic")),
            other => panic!("{other:?}"),
        }
        let t = svc.request(
            input(pose),
            Arc::new(vec![StoryStep::new("swim")]),
            Arc::new(PlanParams::default()),
        );
        assert!(matches!(
            svc.wait(t, Duration::from_secs(30)).unwrap(),
            JobState::Done(_)
        ));
    }

    #[test]
    fn dropping_with_work_in_flight_cancels_and_joins() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene.clone(), None).unwrap();
        let story = ["sleep", "sit", "swim", "eat", "drink"]
            .map(StoryStep::new)
            .to_vec();
        for _ in 0..5 {
            svc.request(
                input(pose),
                Arc::new(story.clone()),
                Arc::new(PlanParams::default()),
            );
        }
        drop(svc);
        // The scene outlives the service and is still usable.
        assert!(scene.scene.octree().leaf_count() > 0);
    }

    /// The shipped replan (this worker, behind the C ABI) and the benchmarked one (CLI,
    /// benches, tests: `plan::replan_request`) build the same request, over two generations of
    /// replans (the second from a plan whose first waypoint is story step 1) and at all-done.
    #[test]
    fn runtime_and_cli_replan_build_the_same_request() {
        use crate::plan::replan_request;
        let (scene, pose) = setup();
        let story = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
        let params = PlanParams {
            seed: 7,
            ..Default::default()
        };
        let plan = |req: &PlanRequest| plan_with(&scene.scene, scene.prepared(), req, None);
        let first = plan(&PlanRequest::new(pose, story.clone())).unwrap();
        let creature = Creature {
            position: first.curve.eval(0.3),
            heading: first.curve.tangent(0.3),
        };
        let moved = UserPose {
            eye: pose.eye + Vec3::X,
            ..pose
        };
        let job = |done: usize| Job {
            ticket: 1,
            input: ReplanInput {
                viewers: vec![moved],
                creature: Some(creature),
                actions_done: done,
                handover: None,
            },
            lead_ms: DEFAULT_LEAD_MS,
            requested: Instant::now(),
            story: Arc::new(story.clone()),
            params: Arc::new(params.clone()),
            cancel: Arc::new(AtomicBool::new(false)),
        };
        let cli = |previous: &Plan, done: usize| {
            replan_request(previous, done, creature, vec![moved], params.clone())
        };

        let prev = (Arc::new(first.clone()), 0);
        for done in 0..story.len() {
            let runtime = job_request(&job(done), Some(&prev)).unwrap();
            assert_eq!(runtime, cli(&first, done).unwrap(), "done = {done}");
            assert_eq!(runtime.story, story[done..]);
            assert_eq!(runtime.creature, Some(creature));
            let warm: Vec<_> = first.waypoints[done..]
                .iter()
                .map(|w| Some(w.position))
                .collect();
            assert_eq!(runtime.warm_start, warm);
        }

        // Second generation: the worker keeps (plan, actions done when it was planned); the
        // CLI counts done from that plan's first waypoint.
        let second = plan(&job_request(&job(1), Some(&prev)).unwrap()).unwrap();
        let prev = (Arc::new(second.clone()), 1);
        let runtime = job_request(&job(2), Some(&prev)).unwrap();
        assert_eq!(runtime, cli(&second, 1).unwrap());
        assert_eq!(runtime.warm_start, vec![Some(second.waypoints[1].position)]);

        // Everything done: both refuse (their messages count from different steps).
        for all in [job_request(&job(3), Some(&prev)), cli(&second, 2)] {
            assert!(matches!(all, Err(PlanError::Invalid(_))), "{all:?}");
        }
    }

    #[test]
    fn replans_warm_start_from_the_previous_plan() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let story = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
        let t = svc.request(
            input(pose),
            Arc::new(story.clone()),
            Arc::new(PlanParams::default()),
        );
        let JobState::Done(first) = svc.wait(t, Duration::from_secs(30)).unwrap() else {
            panic!()
        };
        let at = first.curve.eval(0.5);
        let creature = Creature {
            position: at,
            heading: first.curve.tangent(0.5),
        };
        let moved = UserPose {
            eye: pose.eye + Vec3::X,
            ..pose
        };
        let t = svc.request(
            ReplanInput {
                viewers: vec![moved],
                creature: Some(creature),
                actions_done: 1,
                handover: None,
            },
            Arc::new(story),
            Arc::new(PlanParams::default()),
        );
        let JobState::Done(next) = svc.wait(t, Duration::from_secs(30)).unwrap() else {
            panic!()
        };
        assert_eq!(next.waypoints.len(), 2);
        assert!(next.curve.eval(0.0).distance(at) < 1e-4);
    }
}
