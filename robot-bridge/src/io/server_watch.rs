//! Whether a Quill server is on the bus: a program that needs one (the bridge, `teach`, the
//! recorder) watches the servers' liveliness tokens (`{prefix}/alive/server/{id}`) and says
//! when one connects or goes, and, when none has shown up a few seconds after start, what
//! to start or which option to change, instead of saying `ready` and hearing nothing.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use zenoh::sample::SampleKind;

/// How long after start a missing server is worth a warning.
pub const GRACE: Duration = Duration::from_secs(3);

/// Watches for servers on `session` under `prefix` for as long as the returned handle is
/// kept. `program` names who is waiting, in the warning.
pub async fn watch(
    session: &zenoh::Session,
    prefix: &str,
    program: &'static str,
) -> Result<ServerWatch, zenoh::Error> {
    let keys = quill_wire::KeySpace::new(prefix);
    let seen = Arc::new(AtomicBool::new(false));
    let on_sample = Arc::clone(&seen);
    let subscriber = session
        .liveliness()
        .declare_subscriber(keys.alive_server(quill_wire::keys::ANY))
        .history(true)
        .callback(move |sample| {
            let key = sample.key_expr().as_str();
            let id = key.rsplit('/').next().unwrap_or(key);
            match sample.kind() {
                SampleKind::Put => {
                    on_sample.store(true, Ordering::SeqCst);
                    tracing::info!(server = %id, "connected to quill-server");
                }
                SampleKind::Delete => {
                    tracing::warn!(server = %id, "quill-server gone; waiting for it to come back");
                }
            }
        })
        .await?;
    let later = Arc::clone(&seen);
    let warning = tokio::spawn(async move {
        tokio::time::sleep(GRACE).await;
        if !later.load(Ordering::SeqCst) {
            tracing::warn!(
                "{program}: no quill-server on Zenoh after {} s; start `quill-server serve` \
                 (it listens on tcp/127.0.0.1:7447), or give --zenoh with a configuration \
                 that reaches your server or router (deploy/zenoh/ has examples)",
                GRACE.as_secs()
            );
        }
    });
    Ok(ServerWatch {
        seen,
        _subscriber: subscriber,
        warning,
    })
}

/// A running watch; dropping it ends it.
pub struct ServerWatch {
    seen: Arc<AtomicBool>,
    _subscriber: zenoh::pubsub::Subscriber<()>,
    warning: tokio::task::JoinHandle<()>,
}

impl ServerWatch {
    /// Whether a server has been seen since the watch began.
    pub fn seen(&self) -> bool {
        self.seen.load(Ordering::SeqCst)
    }
}

impl Drop for ServerWatch {
    fn drop(&mut self) {
        self.warning.abort();
    }
}
