//! The learner service on a thread, for tests that play or run its actors
//! in the same process (included by path from the learner's and the actor's
//! test crates).

use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;
use striker_learner::service::{LearnerReport, LearnerServiceConfig, Phase, StatusBoard};
use striker_proto::Shutdown;
use striker_proto::transport::Transport;

/// Starts the service on `t` and returns once its subscribers are open (so
/// actors may start), or panics after `start`.
pub fn start_learner(
    config: LearnerServiceConfig,
    t: &Arc<dyn Transport>,
    start: Duration,
) -> (JoinHandle<LearnerReport>, Shutdown, StatusBoard) {
    let (shutdown, board) = (Shutdown::new(), StatusBoard::new());
    let (s, b, t) = (shutdown.clone(), board.clone(), t.clone());
    let h =
        std::thread::spawn(move || striker_learner::service::run(config, vec![t], &s, &b).unwrap());
    board
        .wait_until(start, |s| s.phase != Phase::Starting)
        .expect("learner started");
    (h, shutdown, board)
}
