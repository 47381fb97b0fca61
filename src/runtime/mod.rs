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
use std::sync::atomic::{
    AtomicBool, AtomicPtr, AtomicU8, AtomicU32, AtomicU64, AtomicUsize, Ordering, fence,
};
use std::sync::{Arc, OnceLock};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

pub mod stream;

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

/// What a planner plans on: a fixed scene, or a live world that changes between requests.
pub trait SceneSource: Send + Sync {
    /// The scene and obstacles as they are now (cheap: `Arc` clones and a short copy).
    fn snapshot(&self) -> Snapshot;
}

/// One request's view of the world: immutable while it is planned.
#[derive(Clone)]
pub struct Snapshot {
    /// The scene.
    pub scene: Arc<SharedScene>,
    /// The dynamic obstacles.
    pub obstacles: Arc<Vec<crate::scene::obstacle::Obstacle>>,
    /// (scene version, obstacle version) of the source; a fixed scene is `(1, 1)`.
    pub version: (u64, u64),
}

impl SceneSource for Arc<SharedScene> {
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            scene: self.clone(),
            obstacles: Arc::new(Vec::new()),
            version: (1, 1),
        }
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

/// How often an idle worker looks for a request during [`IDLE_POLL_WINDOW`] after its last
/// job. A request then needs no wake-up: measured here, unparking a thread costs the calling
/// thread 4–5 µs at the median and milliseconds in the tail, however little it does.
const IDLE_POLL: Duration = Duration::from_millis(1);
/// How long after its last job (or its start) a worker keeps looking for requests before it
/// sleeps until one wakes it. An app replans while its user moves; a still user costs nothing.
/// None on Windows: there a timed wait lasts a timer tick (15.6 ms unless the app raised the
/// timer resolution), which would delay every request, and a woken below-normal-priority
/// worker does not preempt the engine's normal-priority thread anyway.
const IDLE_POLL_WINDOW: Duration = if cfg!(windows) {
    Duration::ZERO
} else {
    Duration::from_secs(2)
};

/// Tickets whose outcome is kept for polling: the newest this many.
const KEEP_RESULTS: usize = 16;

// A ticket's state ([`Slot::state`]).
const PENDING: u8 = 0;
const RUNNING: u8 = 1;
const FINISHED: u8 = 2;
const CANCELLED: u8 = 3;

/// One ticket's outcome, shared by the request that made it, the job and the pollers.
struct Slot {
    ticket: Ticket,
    /// [`PENDING`] → [`RUNNING`] → [`FINISHED`] (`outcome` set) or [`CANCELLED`];
    /// [`PENDING`] → [`CANCELLED`].
    state: AtomicU8,
    /// Done or Failed, set once before `state` becomes [`FINISHED`].
    outcome: OnceLock<JobState>,
    /// Set to stop the job (superseded, cancelled, shutting down); read between iterations.
    cancel: AtomicBool,
}

impl Slot {
    fn new(ticket: Ticket) -> Arc<Slot> {
        Arc::new(Slot {
            ticket,
            state: AtomicU8::new(PENDING),
            outcome: OnceLock::new(),
            cancel: AtomicBool::new(false),
        })
    }
    fn job_state(&self) -> JobState {
        match self.state.load(Ordering::Acquire) {
            PENDING => JobState::Pending,
            RUNNING => JobState::Running,
            FINISHED => self.outcome.get().cloned().unwrap_or(JobState::Cancelled),
            _ => JobState::Cancelled,
        }
    }
    /// Pending → Cancelled; `false` if the job had started (or ended) already.
    fn cancel_pending(&self) -> bool {
        self.state
            .compare_exchange(PENDING, CANCELLED, Ordering::AcqRel, Ordering::Acquire)
            .is_ok()
    }
}

// `pending` hands jobs to the worker through a raw pointer, which the compiler does not check.
const _: () = {
    const fn send<T: Send>() {}
    send::<Job>();
};

struct Job {
    slot: Arc<Slot>,
    input: ReplanInput,
    /// The handover's lead, milliseconds (resolved when the request was made).
    lead_ms: f32,
    /// When the request was made.
    requested: Instant,
    story: Arc<Vec<StoryStep>>,
    params: Arc<PlanParams>,
}

/// State shared by the engine's threads and the worker. `request`, `poll` and `cancel` use
/// atomics only: no lock the worker could hold, so their cost does not depend on what the
/// worker is doing or on when the scheduler runs it (a lock held by a preempted worker, or a
/// worker woken from a lock it waited on, cost the calling thread milliseconds).
struct Shared {
    /// The next ticket to issue.
    next: AtomicU64,
    /// The newest request not yet taken by the worker (a `Box<Job>`; null for none). Only ever
    /// swapped, so whoever swaps a job out owns it.
    pending: AtomicPtr<Job>,
    /// The ticket being planned (0 for none).
    running: AtomicU64,
    /// Slots of the newest [`KEEP_RESULTS`] tickets, at `ticket % KEEP_RESULTS`. Only the
    /// engine's threads lock these (for a pointer copy); the worker never does.
    ring: Vec<Mutex<Option<Arc<Slot>>>>,
    /// The worker is parked until a request unparks it (after [`IDLE_POLL_WINDOW`] without
    /// work); before that it looks for work every [`IDLE_POLL`] and no request wakes it.
    sleeping: AtomicBool,
    /// [`auto_lead_ms`] of the latest latencies, as `f32` bits (written by the worker).
    auto_lead: AtomicU32,
    shutdown: AtomicBool,
    /// Serialises `request` among engine threads (the worker never takes it).
    request_order: Mutex<()>,
    /// Threads blocked in [`ReplanService::wait`]: only then does a final state notify.
    waiters: AtomicUsize,
    wait_lock: Mutex<()>,
    done: Condvar,
    /// `request` waits, between publishing its job and superseding the running one, until
    /// the worker runs that job: a test forces the interleaving that is otherwise rare.
    #[cfg(test)]
    await_take_after_publish: bool,
    /// Requests in which the worker was running the job when `request` went on.
    #[cfg(test)]
    taken_after_publish: AtomicUsize,
}

impl Shared {
    fn new() -> Shared {
        Shared {
            next: AtomicU64::new(1),
            pending: AtomicPtr::new(std::ptr::null_mut()),
            running: AtomicU64::new(0),
            ring: (0..KEEP_RESULTS).map(|_| Mutex::new(None)).collect(),
            sleeping: AtomicBool::new(false),
            auto_lead: AtomicU32::new(DEFAULT_LEAD_MS.to_bits()),
            shutdown: AtomicBool::new(false),
            request_order: Mutex::new(()),
            waiters: AtomicUsize::new(0),
            wait_lock: Mutex::new(()),
            done: Condvar::new(),
            #[cfg(test)]
            await_take_after_publish: false,
            #[cfg(test)]
            taken_after_publish: AtomicUsize::new(0),
        }
    }
    /// `f` of the ticket's slot, read in place (no reference count is touched).
    fn with_slot<T>(
        &self,
        ticket: Ticket,
        f: impl FnOnce(&Arc<Slot>) -> T,
    ) -> Result<T, TicketError> {
        if ticket == 0 || ticket >= self.next.load(Ordering::Acquire) {
            return Err(TicketError::Invalid);
        }
        match &*self.ring[(ticket % KEEP_RESULTS as u64) as usize].lock() {
            Some(s) if s.ticket == ticket => Ok(f(s)),
            _ => Err(TicketError::Expired),
        }
    }
    fn slot(&self, ticket: Ticket) -> Result<Arc<Slot>, TicketError> {
        self.with_slot(ticket, Arc::clone)
    }
    /// Raises the cancel flag of the job being planned if its ticket is older than `newer`.
    /// (Its slot is in the ring: were it not, [`KEEP_RESULTS`] newer requests would have
    /// cancelled it already.) The worker may already be planning the job of `newer` itself:
    /// it can take that job the moment `request` publishes it, before `request` gets here.
    fn cancel_running_before(&self, newer: Ticket) {
        let r = self.running.load(Ordering::SeqCst);
        if r != 0 && r < newer {
            let _ = self.with_slot(r, |s| s.cancel.store(true, Ordering::SeqCst));
        }
    }
    /// Wakes the threads in [`ReplanService::wait`], if there are any.
    /// The notifier's half of the handshake with [`ReplanService::wait`]: its state store,
    /// this fence and the read of `waiters` against the waiter's increment, its fence and its
    /// read of the state.
    fn notify_waiters(&self) {
        fence(Ordering::SeqCst);
        if self.waiters.load(Ordering::SeqCst) > 0 {
            // Taking the lock orders this after a waiter that checked the state under it is
            // inside `wait`; the lock is released before notifying, so nobody waits on it
            // while the notifier runs.
            drop(self.wait_lock.lock());
            self.done.notify_all();
        }
    }
    /// Takes the pending job, if any.
    fn take_pending(&self) -> Option<Box<Job>> {
        let p = self.pending.swap(std::ptr::null_mut(), Ordering::SeqCst);
        // SAFETY: non-null pointers in `pending` come from `Box::into_raw` in `request`, and
        // the swap made this thread their only owner.
        (!p.is_null()).then(|| unsafe { Box::from_raw(p) })
    }
}

impl Drop for Shared {
    fn drop(&mut self) {
        // A job still pending when the last owner goes (none after `ReplanService::drop`).
        drop(self.take_pending());
    }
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
        Self::with_source(Arc::new(scene), observer)
    }

    /// Starts the worker thread for a scene source (a live world): each job plans on the
    /// source's snapshot taken when the worker starts it.
    pub fn with_source(
        source: Arc<dyn SceneSource>,
        observer: Option<Observer>,
    ) -> std::io::Result<ReplanService> {
        Self::spawn(Shared::new(), source, observer)
    }

    /// Starts the worker thread on `shared` (fresh from [`Shared::new`]).
    fn spawn(
        shared: Shared,
        source: Arc<dyn SceneSource>,
        observer: Option<Observer>,
    ) -> std::io::Result<ReplanService> {
        let shared = Arc::new(shared);
        let s = shared.clone();
        let worker = std::thread::Builder::new()
            .name("dragonpath-planner".into())
            .spawn(move || worker(s, source, observer))?;
        Ok(ReplanService {
            shared,
            worker: Some(worker),
        })
    }

    /// Queues a plan and returns at once. A newer request supersedes (cancels) any older one
    /// that has not finished. Story and parameters are shared, not copied: callers that
    /// change them pass new `Arc`s. Never waits for the worker: atomic operations, two small
    /// allocations, locks only engine threads take, and a wake-up of the worker only when it
    /// has been idle for [`IDLE_POLL_WINDOW`].
    pub fn request(
        &self,
        input: ReplanInput,
        story: Arc<Vec<StoryStep>>,
        params: Arc<PlanParams>,
    ) -> Ticket {
        let sh = &*self.shared;
        let lead_ms = input
            .handover
            .as_ref()
            .and_then(|h| h.lead_ms)
            .unwrap_or_else(|| f32::from_bits(sh.auto_lead.load(Ordering::Relaxed)));
        let requested = Instant::now();
        // Tickets, ring places and the mailbox in one order even when several engine threads
        // request at once (a newer ticket must never be superseded by an older one). Only
        // engine threads take this lock.
        let (ticket, old, evicted) = {
            let _order = sh.request_order.lock();
            let ticket = sh.next.load(Ordering::Relaxed);
            let job = Box::new(Job {
                slot: Slot::new(ticket),
                input,
                lead_ms,
                requested,
                story,
                params,
            });
            let evicted = sh.ring[(ticket % KEEP_RESULTS as u64) as usize]
                .lock()
                .replace(job.slot.clone());
            // Published after its slot, so a ticket below `next` is in the ring.
            sh.next.store(ticket + 1, Ordering::Release);
            #[cfg(test)]
            let probe = job.slot.clone();
            let old = sh.pending.swap(Box::into_raw(job), Ordering::SeqCst);
            #[cfg(test)]
            if sh.await_take_after_publish {
                // Until the worker runs this job, or has finished it (this thread was not
                // scheduled in time: the round does not count).
                let until = Instant::now() + Duration::from_secs(5);
                while sh.running.load(Ordering::SeqCst) != ticket
                    && probe.state.load(Ordering::SeqCst) < FINISHED
                    && Instant::now() < until
                {
                    std::hint::spin_loop();
                }
                if sh.running.load(Ordering::SeqCst) == ticket {
                    sh.taken_after_publish.fetch_add(1, Ordering::SeqCst);
                }
            }
            // The running job is superseded, unless it is this one: the worker may have taken
            // it since the swap. (An older job the worker took before the swap but marks
            // `running` only after this read is not missed: the worker checks `pending` once
            // it is `running`, finds this job there and cancels its own, so one of the two
            // sides sees the other.)
            sh.cancel_running_before(ticket);
            (ticket, old, evicted)
        };
        drop(evicted);
        if !old.is_null() {
            // SAFETY: from `Box::into_raw` above (an earlier call); the swap made it ours.
            let old = unsafe { Box::from_raw(old) };
            old.slot.cancel_pending();
            sh.notify_waiters();
        }
        // A wake-up (a system call, whose cost is the scheduler's) only for a worker that has
        // been idle for a while; a busy or recently busy one finds the job itself.
        if sh.sleeping.load(Ordering::SeqCst)
            && let Some(w) = &self.worker
        {
            w.thread().unpark();
        }
        ticket
    }

    /// The lead a request without its own gets now ([`auto_lead_ms`] of the latest
    /// latencies), milliseconds.
    pub fn auto_lead_ms(&self) -> f32 {
        f32::from_bits(self.shared.auto_lead.load(Ordering::Relaxed))
    }

    /// The state of a request. Never waits for the worker: atomic loads and a ring entry's
    /// lock, which only engine threads take.
    pub fn poll(&self, ticket: Ticket) -> Result<JobState, TicketError> {
        self.shared.with_slot(ticket, |s| s.job_state())
    }

    /// Blocks until the request is final or `timeout` passes; returns its state then.
    pub fn wait(&self, ticket: Ticket, timeout: Duration) -> Result<JobState, TicketError> {
        let sh = &*self.shared;
        let slot = sh.slot(ticket)?;
        let until = Instant::now() + timeout;
        sh.waiters.fetch_add(1, Ordering::SeqCst);
        fence(Ordering::SeqCst);
        let mut g = sh.wait_lock.lock();
        let state = loop {
            let s = slot.job_state();
            if s.is_final() || sh.done.wait_until(&mut g, until).timed_out() {
                break slot.job_state();
            }
        };
        drop(g);
        sh.waiters.fetch_sub(1, Ordering::SeqCst);
        Ok(state)
    }

    /// Cancels a request if it has not finished (a finished one is left as it is).
    pub fn cancel(&self, ticket: Ticket) -> Result<(), TicketError> {
        let slot = self.shared.slot(ticket)?;
        slot.cancel.store(true, Ordering::SeqCst);
        if slot.cancel_pending() {
            self.shared.notify_waiters();
        }
        Ok(())
    }
}

impl Drop for ReplanService {
    /// Cancels work in flight and joins the worker.
    fn drop(&mut self) {
        let sh = &*self.shared;
        sh.shutdown.store(true, Ordering::SeqCst);
        if let Some(j) = sh.take_pending() {
            j.slot.cancel_pending();
        }
        sh.cancel_running_before(Ticket::MAX);
        if let Some(w) = self.worker.take() {
            w.thread().unpark();
            let _ = w.join();
        }
        sh.notify_waiters();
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

/// What is left of a request's deadline once it waited past it, milliseconds: the beam of
/// starts and one annealing step, the best plan so far.
const MIN_DEADLINE_MS: f32 = 1.0;

/// Plans one job ([`job_request`]); with a handover, its curve starts with the flown curve up
/// to the join ([`handover::splice`]).
fn run_job(
    scene: &Scene,
    prepared: &Prepared,
    obstacles: &[crate::scene::obstacle::Obstacle],
    job: &Job,
    previous: Option<&(Arc<Plan>, usize)>,
) -> Result<Plan, PlanError> {
    #[cfg(any(test, feature = "test-hooks"))]
    if job.story.iter().any(|s| s.action == "__panic__") {
        panic!("forced test panic");
    }
    let mut req = job_request(job, previous)?;
    req.obstacles = obstacles.to_vec();
    // An engine's deadline is on its request: the time it waited before planning began (the
    // per-scene setup, the plan before it) counts. Past it, the least search still runs.
    if let Some(d) = req.params.deadline_ms {
        let waited = job.requested.elapsed().as_secs_f32() * 1e3;
        req.params.deadline_ms = Some((d - waited).max(MIN_DEADLINE_MS));
    }
    let mut plan = plan_with(scene, prepared, &req, Some(&job.slot.cancel))?;
    if let (Some(h), Some(j)) = (&job.input.handover, job_join(job)?) {
        handover::splice(&mut plan, &h.flying.curve, &j, scene, &req.viewers[0]);
    }
    Ok(plan)
}

/// Marks the calling thread as background work: on Linux and Android `SCHED_BATCH` (its normal
/// share of the CPU, but a wake-up of it does not preempt the running thread, so waking the
/// worker does not take the core from the engine's thread that made the request); on Windows
/// below-normal priority, as engines run their own background jobs. Best effort.
fn background_thread() {
    // (Miri has no scheduler to ask.)
    #[cfg(all(any(target_os = "linux", target_os = "android"), not(miri)))]
    // SAFETY: plain system calls on the calling thread's own id.
    unsafe {
        let tid = libc::syscall(libc::SYS_gettid) as libc::pid_t;
        let param = libc::sched_param { sched_priority: 0 };
        libc::sched_setscheduler(tid, libc::SCHED_BATCH, &param);
    }
    #[cfg(all(windows, not(miri)))]
    {
        const THREAD_PRIORITY_BELOW_NORMAL: i32 = -1;
        unsafe extern "system" {
            fn GetCurrentThread() -> *mut std::ffi::c_void;
            fn SetThreadPriority(thread: *mut std::ffi::c_void, priority: i32) -> i32;
        }
        // SAFETY: the pseudo-handle of the calling thread, a documented priority value.
        unsafe {
            SetThreadPriority(GetCurrentThread(), THREAD_PRIORITY_BELOW_NORMAL);
        }
    }
}

fn worker(shared: Arc<Shared>, source: Arc<dyn SceneSource>, observer: Option<Observer>) {
    background_thread();
    // The last plan and the story index its first waypoint had, for warm starts; the latest
    // request-to-result times, milliseconds, newest last. Only this thread reads them.
    let mut previous: Option<(Arc<Plan>, usize)> = None;
    let mut latencies: VecDeque<f32> = VecDeque::new();
    // The slots of the newest finished jobs, so that the last reference to a plan is dropped
    // here and not by the `request` that evicts its slot from the ring: freeing memory another
    // thread allocated takes that thread's allocator lock, which cost the engine's thread
    // microseconds per request (`dragonpath bench`). A slot this deque lets go of has left the
    // ring already: `KEEP_RESULTS` newer tickets were issued before they finished.
    let mut kept: VecDeque<Arc<Slot>> = VecDeque::with_capacity(KEEP_RESULTS + 1);
    // The per-scene setup (candidate lists, leaf centres, triangle tiles, the exact-occlusion
    // mesh) is built once per scene and shared by its planners; building it now, on this
    // thread, spares the first request that cost when it comes later. A request made at once
    // waits for it here, as it would inside its plan.
    let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let snap = source.snapshot();
        snap.scene.prepared();
        snap.scene.scene.exact_mesh();
    }));
    let mut idle_since = Instant::now();
    loop {
        if shared.shutdown.load(Ordering::SeqCst) {
            return;
        }
        let Some(job) = shared.take_pending() else {
            if idle_since.elapsed() < IDLE_POLL_WINDOW {
                std::thread::park_timeout(IDLE_POLL);
                continue;
            }
            // Long idle: sleep until a request unparks. The flag is raised before the last
            // look at the mailbox and `request` reads it after storing its job, so one of the
            // two sees the other.
            shared.sleeping.store(true, Ordering::SeqCst);
            if shared.pending.load(Ordering::SeqCst).is_null()
                && !shared.shutdown.load(Ordering::SeqCst)
            {
                std::thread::park();
            }
            shared.sleeping.store(false, Ordering::SeqCst);
            idle_since = Instant::now();
            continue;
        };
        if job
            .slot
            .state
            .compare_exchange(PENDING, RUNNING, Ordering::AcqRel, Ordering::Acquire)
            .is_err()
        {
            continue; // cancelled while pending
        }
        shared.running.store(job.slot.ticket, Ordering::SeqCst);
        // A request that came between the take and the store above did not see this job
        // running: it is superseded all the same.
        // Likewise a `ReplanService::drop` that found neither a pending nor a running job.
        if !shared.pending.load(Ordering::SeqCst).is_null()
            || shared.shutdown.load(Ordering::SeqCst)
        {
            job.slot.cancel.store(true, Ordering::SeqCst);
        }
        // No lock is held while planning.
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let snap = source.snapshot();
            let s = &snap.scene;
            run_job(
                &s.scene,
                s.prepared(),
                &snap.obstacles,
                &job,
                previous.as_ref(),
            )
        }));
        let state = match outcome {
            Ok(Ok(p)) => JobState::Done(Arc::new(p)),
            Ok(Err(PlanError::Cancelled)) => JobState::Cancelled,
            Ok(Err(e)) => JobState::Failed(JobError::Plan(e)),
            Err(p) => JobState::Failed(JobError::Panic(panic_message(&*p))),
        };
        if let JobState::Done(p) = &state {
            previous = Some((p.clone(), job.input.actions_done));
            latencies.push_back(job.requested.elapsed().as_secs_f32() * 1e3);
            while latencies.len() > LATENCY_WINDOW {
                latencies.pop_front();
            }
            shared.auto_lead.store(
                auto_lead_ms(latencies.make_contiguous()).to_bits(),
                Ordering::Relaxed,
            );
        }
        if state == JobState::Cancelled {
            job.slot.state.store(CANCELLED, Ordering::SeqCst);
        } else {
            let _ = job.slot.outcome.set(state.clone());
            job.slot.state.store(FINISHED, Ordering::SeqCst);
        }
        shared.running.store(0, Ordering::SeqCst);
        idle_since = Instant::now();
        kept.push_back(job.slot.clone());
        if kept.len() > KEEP_RESULTS {
            kept.pop_front();
        }
        shared.notify_waiters();
        if let Some(o) = &observer {
            let _ = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                o(job.slot.ticket, &state)
            }));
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
    fn the_sixteen_newest_tickets_are_kept_older_ones_expire() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let story = Arc::new(["sleep", "sit"].map(StoryStep::new).to_vec());
        let params = Arc::new(PlanParams::default());
        let tickets: Vec<Ticket> = (0..40)
            .map(|_| svc.request(input(pose), story.clone(), params.clone()))
            .collect();
        let last = *tickets.last().unwrap();
        assert!(matches!(
            svc.wait(last, Duration::from_secs(30)).unwrap(),
            JobState::Done(_)
        ));
        for &t in &tickets {
            let newest = last - t < KEEP_RESULTS as u64;
            match svc.poll(t) {
                Ok(s) => assert!(newest && s.is_final(), "ticket {t}: {s:?}"),
                Err(e) => assert!(!newest && e == TicketError::Expired, "ticket {t}: {e:?}"),
            }
        }
        assert_eq!(svc.poll(last + 1), Err(TicketError::Invalid));
    }

    /// Past its polling window the worker sleeps until a request wakes it: the wake-up path
    /// (and the flag that decides it) must not lose a request.
    #[test]
    fn a_request_after_the_worker_fell_asleep_wakes_it() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let story = Arc::new(vec![StoryStep::new("sit")]);
        let params = Arc::new(PlanParams::default());
        for _ in 0..2 {
            let until = Instant::now() + IDLE_POLL_WINDOW + Duration::from_secs(5);
            while !svc.shared.sleeping.load(Ordering::SeqCst) {
                assert!(
                    Instant::now() < until,
                    "the idle worker never went to sleep"
                );
                std::thread::sleep(Duration::from_millis(20));
            }
            let t = svc.request(input(pose), story.clone(), params.clone());
            assert!(matches!(
                svc.wait(t, Duration::from_secs(30)).unwrap(),
                JobState::Done(_)
            ));
        }
    }

    #[test]
    fn cancelling_a_pending_request_makes_it_cancelled_at_once() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        let story = Arc::new(["sleep", "sit", "swim", "eat"].map(StoryStep::new).to_vec());
        let params = Arc::new(PlanParams::default());
        // The first keeps the worker busy; the second waits behind it.
        let busy = svc.request(input(pose), story.clone(), params.clone());
        let t = svc.request(input(pose), story.clone(), params.clone());
        if svc.poll(t).unwrap() == JobState::Pending {
            svc.cancel(t).unwrap();
            assert_eq!(svc.poll(t).unwrap(), JobState::Cancelled);
        }
        let s = svc.wait(t, Duration::from_secs(30)).unwrap();
        assert!(s.is_final(), "{s:?}");
        assert!(svc.wait(busy, Duration::from_secs(30)).unwrap().is_final());
    }

    /// The C++ wrapper's test once saw its only request cancelled: the worker took the job
    /// the moment `request` published it, and `request` then superseded "the running job",
    /// which was that same job. The hook makes that interleaving happen (and counts the
    /// requests where it did: one that the scheduler kept waiting until the plan was done does
    /// not count). Not on Windows, where an idle worker sleeps until the request unparks it,
    /// after the hook.
    #[test]
    #[cfg_attr(windows, ignore = "the worker does not poll for work on Windows")]
    fn a_request_never_supersedes_itself_when_the_worker_takes_it_at_once() {
        let (scene, pose) = setup();
        let mut shared = Shared::new();
        shared.await_take_after_publish = true;
        let svc = ReplanService::spawn(shared, Arc::new(scene), None).unwrap();
        // Four steps: a plan long enough that the requesting thread sees it running.
        let story = Arc::new(["sleep", "sit", "swim", "eat"].map(StoryStep::new).to_vec());
        let params = Arc::new(PlanParams::default());
        // Up to 40 rounds, until the interleaving happened twice: on a loaded machine the
        // scheduler sometimes keeps the requesting thread waiting until the plan is done (5
        // fixed rounds once saw it in none, under a parallel build).
        let mut rounds = 0;
        while rounds < 40 && svc.shared.taken_after_publish.load(Ordering::SeqCst) < 2 {
            // Each request comes while the worker polls for work (it finished the last one
            // just now), so it takes the job while `request` waits.
            let t = svc.request(input(pose), story.clone(), params.clone());
            let s = svc.wait(t, Duration::from_secs(30)).unwrap();
            assert!(matches!(s, JobState::Done(_)), "round {rounds}: {s:?}");
            rounds += 1;
        }
        let forced = svc.shared.taken_after_publish.load(Ordering::SeqCst);
        assert!(
            forced >= 1,
            "the worker ran the job inside the request in none of {rounds} rounds"
        );
    }

    /// Requests from several threads at once (the C ABI allows it): every ticket is distinct,
    /// each one still kept ends final, and the newest gets a plan.
    #[test]
    fn requests_from_several_threads_all_end_and_the_newest_is_planned() {
        let (scene, pose) = setup();
        let svc = Arc::new(ReplanService::new(scene, None).unwrap());
        let story = Arc::new(["sleep", "sit"].map(StoryStep::new).to_vec());
        let params = Arc::new(PlanParams::default());
        let mut all: Vec<Ticket> = std::thread::scope(|sc| {
            let hs: Vec<_> = (0..4)
                .map(|_| {
                    let (svc, story, params) = (svc.clone(), story.clone(), params.clone());
                    sc.spawn(move || {
                        (0..50)
                            .map(|_| {
                                let t = svc.request(input(pose), story.clone(), params.clone());
                                let _ = svc.poll(t);
                                t
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            hs.into_iter().flat_map(|h| h.join().unwrap()).collect()
        });
        all.sort_unstable();
        let n = all.len();
        all.dedup();
        assert_eq!(all.len(), n, "tickets are unique");
        let last = *all.last().unwrap();
        assert!(matches!(
            svc.wait(last, Duration::from_secs(30)).unwrap(),
            JobState::Done(_)
        ));
        for &t in &all {
            if let Ok(s) = svc.wait(t, Duration::from_secs(30)) {
                assert!(s.is_final(), "ticket {t}: {s:?}");
            }
        }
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

    /// An engine's deadline is on its request: a request that waited past it before its plan
    /// began gets the best plan so far (flagged), one that did not runs to convergence.
    #[test]
    fn a_requests_deadline_counts_the_time_it_waited() {
        let (scene, pose) = setup();
        let story = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
        let params = PlanParams {
            deadline_ms: Some(60_000.0),
            ..Default::default()
        };
        let job = |waited: Duration| Job {
            slot: Slot::new(1),
            input: ReplanInput {
                viewers: vec![pose],
                creature: None,
                actions_done: 0,
                handover: None,
            },
            lead_ms: DEFAULT_LEAD_MS,
            requested: Instant::now()
                .checked_sub(waited)
                .expect("the clock goes back that far"),
            story: Arc::new(story.clone()),
            params: Arc::new(params.clone()),
        };
        let plan =
            |waited| run_job(&scene.scene, scene.prepared(), &[], &job(waited), None).unwrap();
        let fresh = plan(Duration::ZERO);
        assert!(!fresh.deadline_hit, "a minute is plenty for this plan");
        let late = plan(Duration::from_secs(120));
        assert!(
            late.deadline_hit,
            "waited past its deadline: the best plan so far"
        );
        assert_eq!(late.waypoints.len(), story.len());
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
            slot: Slot::new(1),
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

    /// An evaluation of a composite cubic Bézier written apart from `plan::bezier` (Bernstein
    /// form in f64, its own arc length from 512 chords per piece), to measure handovers with.
    struct Independent {
        pieces: Vec<[glam::DVec3; 4]>,
        /// (global parameter, arc length) samples.
        table: Vec<(f64, f64)>,
    }

    impl Independent {
        fn new(c: &crate::plan::bezier::Bezier) -> Independent {
            let pieces: Vec<[glam::DVec3; 4]> =
                c.pieces().iter().map(|p| p.map(|v| v.as_dvec3())).collect();
            let mut me = Independent {
                pieces,
                table: vec![(0.0, 0.0)],
            };
            const M: usize = 512;
            let mut s = 0.0;
            for i in 0..me.pieces.len() {
                let mut prev = me.point(i as f64);
                for k in 1..=M {
                    let t = i as f64 + k as f64 / M as f64;
                    let q = me.point(t);
                    s += prev.distance(q);
                    me.table.push((t, s));
                    prev = q;
                }
            }
            me
        }
        fn piece(&self, t: f64) -> (&[glam::DVec3; 4], f64) {
            let i = (t.floor().max(0.0) as usize).min(self.pieces.len() - 1);
            (&self.pieces[i], (t - i as f64).clamp(0.0, 1.0))
        }
        fn point(&self, t: f64) -> glam::DVec3 {
            let (p, u) = self.piece(t);
            let v = 1.0 - u;
            p[0] * (v * v * v)
                + p[1] * (3.0 * v * v * u)
                + p[2] * (3.0 * v * u * u)
                + p[3] * (u * u * u)
        }
        /// The unit direction of flight: the derivative, or the chord ahead where it vanishes.
        fn direction(&self, t: f64) -> glam::DVec3 {
            let (p, u) = self.piece(t);
            let v = 1.0 - u;
            let d = (p[1] - p[0]) * (3.0 * v * v)
                + (p[2] - p[1]) * (6.0 * v * u)
                + (p[3] - p[2]) * (3.0 * u * u);
            if d.length() > 1e-9 {
                return d.normalize();
            }
            let h = 1e-4;
            let (a, b) = if t + h <= self.pieces.len() as f64 {
                (t, t + h)
            } else {
                (t - h, t)
            };
            (self.point(b) - self.point(a)).normalize()
        }
        fn t_at(&self, s: f64) -> f64 {
            let s = s.clamp(0.0, self.table.last().unwrap().1);
            let k = self
                .table
                .partition_point(|x| x.1 < s)
                .clamp(1, self.table.len() - 1);
            let ((t0, s0), (t1, s1)) = (self.table[k - 1], self.table[k]);
            if s1 > s0 {
                t0 + (t1 - t0) * (s - s0) / (s1 - s0)
            } else {
                t0
            }
        }
        fn length(&self) -> f64 {
            self.table.last().unwrap().1
        }
    }

    fn angle_deg(a: glam::DVec3, b: glam::DVec3) -> f64 {
        a.normalize()
            .dot(b.normalize())
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    fn quantiles(v: &mut [f64]) -> String {
        v.sort_by(|a, b| a.total_cmp(b));
        let q = |f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
        format!(
            "p50 {:.4} p90 {:.4} p99 {:.4} max {:.4}",
            q(0.5),
            q(0.9),
            q(0.99),
            q(1.0)
        )
    }

    /// Issue 14, item 6: a creature flying the previous curve at 3 m/s, a result taken 250 ms
    /// after the request (the time is simulated), over 54 situations (3 scenes × 6 user poses
    /// × 3 places on the curve). With the handover, where the engine resumes on the new curve
    /// (the arc length nearest the creature) is within 0.05 m and 2° of where the creature is
    /// on the old one; without it (the old behaviour: the new curve starts where the creature
    /// was at the request) the jump is speed × latency. Jumps are measured with an evaluation
    /// of the curves apart from the code under test; the join itself must be G1 (≤ 2°).
    #[test]
    fn handover_at_250_ms_latency_has_no_visible_jump() {
        use rand::SeedableRng;
        const SPEED: f32 = 3.0;
        const LATENCY_S: f32 = 0.25;
        let (mut pos, mut ang, mut kink) = (Vec::new(), Vec::new(), Vec::new());
        let (mut old_pos, mut old_ang, mut late_pos, mut late_ang) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let (mut situations, mut passed, mut failed_plans) = (0usize, 0usize, 0usize);
        let story = ["sit", "swim", "sleep", "drink"]
            .map(StoryStep::new)
            .to_vec();
        for seed in [2u64, 3, 5] {
            let f = crate::testutil::small(seed);
            let scene = &f.scene;
            let prep = Prepared::new(scene);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let poses = f.standing_poses(&mut rng, 6, 0.35);
            for (k, pose) in poses.into_iter().enumerate() {
                let params = PlanParams {
                    seed: seed * 100 + k as u64,
                    ..Default::default()
                };
                let mut first = PlanRequest::new(pose, story.clone());
                first.params = params.clone();
                let Ok(first) = plan_with(scene, &prep, &first, None) else {
                    failed_plans += 1;
                    continue;
                };
                let first = Arc::new(first);
                let old = Independent::new(&first.curve);
                let moved = UserPose {
                    eye: pose.eye + Vec3::X,
                    ..pose
                };
                for frac in [0.2f32, 0.45, 0.7] {
                    let s0 = frac * first.curve.length();
                    let done = first
                        .waypoints
                        .iter()
                        .filter(|w| first.curve.length_at(w.curve_t) <= s0)
                        .count();
                    if done >= story.len() {
                        continue;
                    }
                    let job = |handover: Option<Handover>, creature: Option<Creature>| Job {
                        slot: Slot::new(1),
                        input: ReplanInput {
                            viewers: vec![moved],
                            creature,
                            actions_done: done,
                            handover,
                        },
                        lead_ms: DEFAULT_LEAD_MS,
                        requested: Instant::now(),
                        story: Arc::new(story.clone()),
                        params: Arc::new(params.clone()),
                    };
                    let prev = Some((first.clone(), 0));
                    let with = run_job(
                        scene,
                        &prep,
                        &[],
                        &job(
                            Some(Handover {
                                flying: first.clone(),
                                at_length: s0,
                                speed: SPEED,
                                lead_ms: None,
                            }),
                            None,
                        ),
                        prev.as_ref(),
                    );
                    let t0 = first.curve.t_at_length(s0);
                    let at_request = Creature {
                        position: first.curve.eval(t0),
                        heading: first.curve.tangent(t0),
                    };
                    let without = run_job(
                        scene,
                        &prep,
                        &[],
                        &job(None, Some(at_request)),
                        prev.as_ref(),
                    );
                    let (Ok(with), Ok(without)) = (with, without) else {
                        failed_plans += 1;
                        continue;
                    };
                    situations += 1;
                    // Where the creature is when the engine takes the result: the engine's
                    // arc length on the old curve, evaluated independently.
                    let at = |latency: f32| {
                        let s = f64::from(s0 + SPEED * latency).min(old.length());
                        let t = old.t_at(s);
                        (old.point(t), old.direction(t))
                    };
                    let new = Independent::new(&with.curve);
                    let resume = |p: glam::DVec3| {
                        let (s, _) = with.curve.nearest_length(p.as_vec3());
                        let t = new.t_at(f64::from(s));
                        (new.point(t), new.direction(t))
                    };
                    let (p, d) = at(LATENCY_S);
                    let (q, e) = resume(p);
                    let (dp, da) = (p.distance(q), angle_deg(d, e));
                    // The join: the last piece of the old curve's part and the new plan's first.
                    let lead_in = first
                        .curve
                        .section(
                            t0,
                            handover::join(&first.curve, s0, SPEED * DEFAULT_LEAD_MS / 1e3).to_t,
                        )
                        .len();
                    let dk = if lead_in > 0 && lead_in < with.curve.piece_count() {
                        let j = lead_in as f64;
                        angle_deg(new.direction(j - 1e-6), new.direction(j))
                            .max(new.point(j - 1e-9).distance(new.point(j)) * 1e3)
                    } else {
                        0.0
                    };
                    if dp <= 0.05 && da <= 2.0 && dk <= 2.0 {
                        passed += 1;
                    }
                    pos.push(dp);
                    ang.push(da);
                    kink.push(dk);
                    // The same, measured with the library's own evaluation.
                    let s_now = s0 + SPEED * LATENCY_S;
                    let (sr, dist) = with
                        .curve
                        .nearest_length(first.curve.point_at_length(s_now));
                    assert!(dist <= 0.05, "library's own distance {dist}");
                    assert!(
                        with.curve
                            .point_at_length(sr)
                            .distance(first.curve.point_at_length(s_now))
                            <= 0.05
                    );
                    // Old behaviour: resume at the start of a curve planned from the request.
                    let old_new = Independent::new(&without.curve);
                    old_pos.push(p.distance(old_new.point(0.0)));
                    old_ang.push(angle_deg(d, old_new.direction(0.0)));
                    // Beyond the lead (400 ms > 300 ms): reported, not asserted.
                    let (p, d) = at(0.4);
                    let (q, e) = resume(p);
                    late_pos.push(p.distance(q));
                    late_ang.push(angle_deg(d, e));
                }
            }
        }
        let rate = passed as f64 / situations as f64;
        let report = format!(
            "{passed}/{situations} handovers pass ({:.1}%), {failed_plans} plans failed\n\
             with the lead: position jump m {}\n                 tangent jump ° {}\n\
             join kink ° (or mm of gap) {}\n\
             old behaviour: position jump m {}\n               tangent jump ° {}\n\
             taken at 400 ms (after the lead): position m {}\n                 tangent ° {}",
            rate * 100.0,
            quantiles(&mut pos),
            quantiles(&mut ang),
            quantiles(&mut kink),
            quantiles(&mut old_pos),
            quantiles(&mut old_ang),
            quantiles(&mut late_pos),
            quantiles(&mut late_ang),
        );
        eprintln!("{report}");
        assert!(situations >= 50, "{report}");
        assert!(rate >= 0.98, "pass rate below 98%: {report}");
        // Without the lead the jump is speed × latency (0.75 m), clearly visible.
        let visible = old_pos.iter().filter(|&&d| d > 0.5).count();
        assert!(visible * 10 >= situations * 9, "old behaviour: {report}");
    }

    /// Through the worker: the automatic lead comes from the measured latency, the result
    /// starts where the creature was and follows the flown curve for speed × lead metres.
    #[test]
    fn a_handover_through_the_service_follows_the_flown_curve_for_the_lead() {
        let (scene, pose) = setup();
        let svc = ReplanService::new(scene, None).unwrap();
        assert_eq!(svc.auto_lead_ms(), DEFAULT_LEAD_MS);
        let story = ["sleep", "sit", "swim"].map(StoryStep::new).to_vec();
        let t = svc.request(
            input(pose),
            Arc::new(story.clone()),
            Arc::new(PlanParams::default()),
        );
        let JobState::Done(first) = svc.wait(t, Duration::from_secs(30)).unwrap() else {
            panic!()
        };
        let lead = svc.auto_lead_ms();
        assert!((50.0..=2000.0).contains(&lead), "{lead}");
        assert!(
            // The lead is clamped to 2 s (a debug or sanitizer build can plan slower).
            lead >= (first.timings.total_ms * 1.25).min(2000.0),
            "{lead} vs {:?}",
            first.timings
        );
        let s0 = 0.5 * first.curve.length();
        let speed = 4.0;
        let t = svc.request(
            ReplanInput {
                viewers: vec![pose],
                creature: None,
                actions_done: 1,
                handover: Some(Handover {
                    flying: first.clone(),
                    at_length: s0,
                    speed,
                    lead_ms: None,
                }),
            },
            Arc::new(story.clone()),
            Arc::new(PlanParams::default()),
        );
        let JobState::Done(next) = svc.wait(t, Duration::from_secs(30)).unwrap() else {
            panic!()
        };
        let travel = speed * lead / 1e3;
        assert!(
            next.curve
                .eval(0.0)
                .distance(first.curve.point_at_length(s0))
                < 1e-3
        );
        for k in 0..=10 {
            let s = travel * k as f32 / 10.0;
            let p = first.curve.point_at_length(s0 + s);
            let (at, d) = next.curve.nearest_length(p);
            assert!(
                d < 1e-3 && (at - s).abs() < 0.02,
                "{k}: {at} vs {s}, {d} m off"
            );
        }
        // The waypoints moved with the curve: each is where its parameter says.
        for w in &next.waypoints {
            assert!(
                next.curve.eval(w.curve_t).distance(w.position) < 0.05,
                "{} at t {} off {} m; curve len {}; all {:?}",
                w.action,
                w.curve_t,
                next.curve.eval(w.curve_t).distance(w.position),
                next.curve.length(),
                next.waypoints
                    .iter()
                    .map(|w| (w.curve_t, w.position))
                    .collect::<Vec<_>>()
            );
        }
        assert!((next.metrics.length - next.curve.length()).abs() < 1e-3);
        // A bad handover fails the job, not the call.
        let t = svc.request(
            ReplanInput {
                viewers: vec![pose],
                creature: None,
                actions_done: 1,
                handover: Some(Handover {
                    flying: first,
                    at_length: f32::NAN,
                    speed,
                    lead_ms: None,
                }),
            },
            Arc::new(story),
            Arc::new(PlanParams::default()),
        );
        assert!(matches!(
            svc.wait(t, Duration::from_secs(30)).unwrap(),
            JobState::Failed(JobError::Plan(PlanError::Invalid(_)))
        ));
    }
}
