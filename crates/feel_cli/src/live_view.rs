//! `--view` / `--view-url` of `feel record` and `feel explore`: stream the
//! session to a Rerun viewer while it is recorded.

use anyhow::Result;
use clap::Args;

#[derive(Args)]
pub struct LiveViewArgs {
    /// Show it in a Rerun viewer as it runs: starts the `rerun` executable on PATH (listening on
    /// 127.0.0.1 only), laid out as `feel view` lays out a live session.
    #[arg(long)]
    view: bool,
    /// Stream to a Rerun viewer (or `rerun --serve-grpc`) already running at this address
    /// instead, e.g. rerun+http://127.0.0.1:9876/proxy.
    #[arg(long, value_name = "URL", conflicts_with = "view")]
    view_url: Option<String>,
}

/// The live view, if asked for.
pub struct Watcher {
    #[cfg(feature = "view")]
    live: Option<feel_view::LiveView>,
    none: feel_log::NoWatch,
}

impl LiveViewArgs {
    /// Opens the viewer asked for (or none).
    #[cfg(feature = "view")]
    pub fn open(&self) -> Result<Watcher> {
        use feel_view::{LiveTarget, LiveView};
        let target = match (&self.view_url, self.view) {
            (Some(url), _) => Some(LiveTarget::Connect(url.clone())),
            (None, true) => Some(LiveTarget::Spawn),
            (None, false) => None,
        };
        let live = target.map(|t| LiveView::open(&t)).transpose()?;
        Ok(Watcher { live, none: feel_log::NoWatch })
    }

    /// Without the viewer built in, asking for it is an error.
    #[cfg(not(feature = "view"))]
    pub fn open(&self) -> Result<Watcher> {
        if self.view || self.view_url.is_some() {
            anyhow::bail!(
                "this feel was built without the Rerun viewer; build the full feel with `cargo build --release -p \
                 feel_cli` for --view"
            );
        }
        Ok(Watcher { none: feel_log::NoWatch })
    }
}

impl Watcher {
    /// What the session's writer tells.
    pub fn watch(&mut self) -> &mut dyn feel_log::Watch {
        #[cfg(feature = "view")]
        if let Some(live) = self.live.as_mut() {
            return live;
        }
        &mut self.none
    }

    /// Sends what is left; a viewer that failed is a warning, never a lost session.
    pub fn finish(self) {
        #[cfg(feature = "view")]
        if let Some(live) = self.live {
            match live.finish() {
                Ok(logged) => eprintln!(
                    "view: streamed {} session{}, {} contacts, {} decisions",
                    logged.sessions,
                    if logged.sessions == 1 { "" } else { "s" },
                    logged.contacts,
                    logged.decisions
                ),
                Err(e) => eprintln!("warning: the live view failed: {e} (the recording is complete)"),
            }
        }
    }
}
