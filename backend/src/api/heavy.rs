//! The map-work pool: rasterising, previews, saves, imports, zone checks
//! and plans run here, on a few low-priority threads of their own, never on
//! the async workers that carry the E-STOP, mission commands and telemetry.
//! The queue is short and never waits: when it is full the request gets
//! 503 `busy` at once. Each job has a time budget; a job past it answers
//! 422 `time_budget` (its thread finishes the work and drops the result, so
//! the pool stays bounded by its threads and queue).

use super::error::ApiError;
use axum::http::StatusCode;
use std::future::Future;
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// Threads doing map work.
pub const WORKERS: usize = 2;
/// Jobs that may wait for a thread; one more is refused with 503.
pub const QUEUE: usize = 4;
/// How long one job may take, queueing included.
pub const TIME_BUDGET: Duration = Duration::from_secs(5);

type Job = Box<dyn FnOnce() + Send>;

/// A bounded pool of map-work threads. Cheap to clone; the threads end when
/// the last clone is dropped.
#[derive(Debug, Clone)]
pub struct HeavyPool {
    jobs: SyncSender<Job>,
    budget: Duration,
}

impl HeavyPool {
    pub fn new(workers: usize, queue: usize, budget: Duration) -> Self {
        let (jobs, rx) = sync_channel::<Job>(queue);
        let rx = Arc::new(Mutex::new(rx));
        for i in 0..workers.max(1) {
            let rx = rx.clone();
            let spawned = std::thread::Builder::new()
                .name(format!("map-work-{i}"))
                .spawn(move || worker(&rx));
            if let Err(e) = spawned {
                tracing::error!(target: "server", "cannot start a map-work thread: {e}");
            }
        }
        Self { jobs, budget }
    }

    /// Queues `f` on the pool now (503 `busy` when the queue is full) and
    /// returns its answer, or 422 `time_budget` when it takes longer than
    /// the budget.
    pub fn run<T, F>(&self, f: F) -> impl Future<Output = Result<T, ApiError>> + Send + 'static
    where
        T: Send + 'static,
        F: FnOnce() -> T + Send + 'static,
    {
        let (tx, rx) = tokio::sync::oneshot::channel();
        let deadline = Instant::now() + self.budget;
        let job: Job = Box::new(move || {
            // Whoever asked has had their answer already: skip the work.
            if Instant::now() >= deadline || tx.is_closed() {
                return;
            }
            let _ = tx.send(f());
        });
        let submitted = match self.jobs.try_send(job) {
            Ok(()) => Ok(rx),
            Err(TrySendError::Full(_)) => Err(busy()),
            Err(TrySendError::Disconnected(_)) => {
                Err(ApiError::unavailable("the map-work pool has stopped"))
            }
        };
        let budget = self.budget;
        async move {
            match tokio::time::timeout(budget, submitted?).await {
                Ok(Ok(v)) => Ok(v),
                Ok(Err(_)) | Err(_) => Err(ApiError::new(
                    StatusCode::UNPROCESSABLE_ENTITY,
                    "time_budget",
                    format!(
                        "the map work took longer than its {} s time budget: use fewer or simpler zones, or larger cells",
                        budget.as_secs_f64()
                    ),
                )
                .with_field("budget")),
            }
        }
    }
}

impl Default for HeavyPool {
    fn default() -> Self {
        Self::new(WORKERS, QUEUE, TIME_BUDGET)
    }
}

fn busy() -> ApiError {
    ApiError::new(
        StatusCode::SERVICE_UNAVAILABLE,
        "busy",
        format!(
            "the map-work queue is full ({WORKERS} running, {QUEUE} waiting); try again shortly"
        ),
    )
}

fn worker(rx: &Mutex<Receiver<Job>>) {
    // Below the async workers and far below the control loop: map work only
    // gets the CPU they leave.
    let _ = thread_priority::set_current_thread_priority(thread_priority::ThreadPriority::Min);
    loop {
        let job = match rx.lock() {
            Ok(rx) => rx.recv(),
            Err(_) => return,
        };
        match job {
            Ok(job) => job(),
            Err(_) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::mpsc::channel;

    #[tokio::test]
    async fn a_full_queue_answers_busy_at_once_and_the_pool_recovers() {
        let pool = HeavyPool::new(1, 1, Duration::from_secs(600));
        let (release_tx, release_rx) = channel::<()>();
        let (started_tx, started_rx) = tokio::sync::oneshot::channel::<()>();
        // One job holds the thread until released, one waits in the queue.
        let running = pool.run(move || {
            let _ = started_tx.send(());
            let _ = release_rx.recv();
            1
        });
        started_rx.await.expect("first job started");
        let queued = pool.run(|| 2);
        let e = pool.run(|| 3).await.expect_err("full");
        assert_eq!(
            (e.status, e.code),
            (StatusCode::SERVICE_UNAVAILABLE, "busy")
        );
        release_tx.send(()).expect("release");
        assert_eq!(running.await, Ok(1));
        assert_eq!(queued.await, Ok(2));
        assert_eq!(pool.run(|| 4).await, Ok(4));
    }

    #[tokio::test(start_paused = true)]
    async fn a_job_past_its_budget_is_a_422_naming_the_budget() {
        let pool = HeavyPool::new(1, 1, Duration::from_millis(50));
        let (tx, rx) = channel::<()>();
        let e = pool
            .run(move || {
                let _ = rx.recv();
            })
            .await
            .expect_err("budget");
        assert_eq!((e.status.as_u16(), e.code), (422, "time_budget"));
        assert_eq!(e.field.as_deref(), Some("budget"));
        drop(tx);
    }
}
