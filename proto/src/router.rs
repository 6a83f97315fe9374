//! A Zenoh router for one run (`plunge run --router`, `plunge serve --router`): it listens
//! on the run's endpoint and both participants connect to it, so neither has to accept
//! connections (a participant behind a firewall or NAT only dials out, to the router's
//! host). With the run key it takes Zenoh's user-password authentication with the run's
//! password, so a participant without the key gets no link through it. One router per
//! run, because Zenoh reads a router's password dictionary once, when it opens
//! (docs/service.md, "Across hosts").
use crate::auth::RunKey;
use crate::transport::{authenticate, link_runtime, session_config, Endpoints, LinkError};

/// A running router; it stops when dropped.
pub struct RunRouter {
    rt: tokio::runtime::Runtime,
    session: Option<zenoh::Session>,
}

impl RunRouter {
    /// Open a router listening on `endpoint` (a Zenoh locator), taking only links that
    /// present `key`'s password when a key is given.
    pub fn open(endpoint: &str, key: Option<&RunKey>, lease_ms: u64) -> Result<Self, LinkError> {
        let endpoints = Endpoints {
            listen: vec![endpoint.to_string()],
            connect: vec![],
        };
        let mut cfg = session_config(&endpoints, lease_ms)?;
        cfg.insert_json5("mode", "\"router\"")
            .map_err(|e| LinkError::Config(format!("mode = router: {e}")))?;
        let dictionary = match key {
            Some(k) => Some(authenticate(&mut cfg, k)?),
            None => None,
        };
        let rt = link_runtime()?;
        let session = rt.block_on(async {
            zenoh::open(cfg)
                .await
                .map_err(|e| LinkError::Zenoh(format!("router on {endpoint}: {e}")))
        })?;
        drop(dictionary);
        Ok(RunRouter {
            rt,
            session: Some(session),
        })
    }
}

impl Drop for RunRouter {
    fn drop(&mut self) {
        if let Some(s) = self.session.take() {
            let _ = self.rt.block_on(async { s.close().await });
        }
    }
}
