//! A spawned loop and the signal that stops it: what a running bridge and a simulated arm
//! both are underneath.

use tokio::sync::watch;
use tokio::task::JoinHandle;

use crate::error::BridgeError;

/// A task that runs until its stop signal turns true (or it fails).
pub(crate) struct Stoppable {
    signal: watch::Sender<bool>,
    task: JoinHandle<Result<(), BridgeError>>,
}

impl Stoppable {
    /// The task and the sender of the signal it watches.
    pub(crate) fn new(
        signal: watch::Sender<bool>,
        task: JoinHandle<Result<(), BridgeError>>,
    ) -> Self {
        Self { signal, task }
    }

    /// Signals the task to stop and waits for it.
    pub(crate) async fn stop(self) -> Result<(), BridgeError> {
        let _ = self.signal.send(true);
        self.join().await
    }

    /// Waits until the task ends; its error, or a panic's, is the result.
    pub(crate) async fn join(self) -> Result<(), BridgeError> {
        self.task
            .await
            .map_err(|e| BridgeError::Zenoh(e.to_string()))?
    }

    /// A sender that stops the task (for signal handlers).
    pub(crate) fn handle(&self) -> watch::Sender<bool> {
        self.signal.clone()
    }
}
