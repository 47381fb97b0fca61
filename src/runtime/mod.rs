//! The replan service (docs/ARCHITECTURE.md §3): one worker thread per planner, a latest-request-wins
//! mailbox, non-blocking polls. Nothing here knows about C.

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
    /// The creature's state; `None` plans from the first waypoint.
    pub creature: Option<Creature>,
    /// Actions of the story already performed: the plan covers `story[actions_done..]`.
    pub actions_done: usize,
}

/// Finished outcomes kept for polling, newest last.
const KEEP_RESULTS: usize = 16;

struct Job {
    ticket: Ticket,
    input: ReplanInput,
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
        g.pending = Some(Job {
            ticket,
            input,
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

/// The request of one job: the story from `actions_done` on, warm-started from the previous
/// plan's places for the same story steps ([`PlanRequest::replan`]).
fn job_request(job: &Job, previous: Option<&(Arc<Plan>, usize)>) -> Result<PlanRequest, PlanError> {
    PlanRequest::replan(
        previous.map(|(plan, first_step)| PreviousPlan {
            plan,
            first_step: *first_step,
        }),
        &job.story,
        job.input.actions_done,
        job.input.creature,
        job.input.viewers.clone(),
        (*job.params).clone(),
    )
}

/// Plans one job ([`job_request`]).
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
    plan_with(&scene.scene, scene.prepared(), &req, Some(&job.cancel))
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
            },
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
