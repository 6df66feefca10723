/*!
A thread that writes an output's messages, so that a slow DDS write (many readers, a reliable
reader that is behind) never delays the loop: the loop hands it a write and goes on; one write
waits at most, and a newer one that finds a write waiting is dropped (the writer is behind; the
next frame comes soon). The cloud has a thread of its own with its buffer pool
([`crate::ros::outputs::cloud`]); the camera's images and registered cloud use this one.
*/

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::ros::NodeError;

/// A write: the messages of one frame, published by the thread.
type Write = Box<dyn FnOnce() + Send>;

/// The thread and its one-slot queue.
pub struct Writer {
    tx: Option<SyncSender<Write>>,
    thread: Option<std::thread::JoinHandle<()>>,
    /// Writes dropped because one was waiting.
    dropped: Arc<AtomicU64>,
}

impl Writer {
    /// Starts the thread `name`.
    pub fn start(name: &str) -> Result<Self, NodeError> {
        let (tx, rx) = mpsc::sync_channel::<Write>(1);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || {
                while let Ok(write) = rx.recv() {
                    write();
                }
            })
            .map_err(|e| NodeError::Ros(e.to_string()))?;
        Ok(Self { tx: Some(tx), thread: Some(thread), dropped: Arc::default() })
    }

    /// Hands `write` to the thread unless one is waiting (then it is dropped). Never blocks.
    pub fn send(&self, write: impl FnOnce() + Send + 'static) {
        let Some(tx) = &self.tx else { return };
        if let Err(TrySendError::Full(_)) = tx.try_send(Box::new(write)) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Writes dropped so far because the thread was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Ends the thread, waiting at most `patience` for a write in progress (the process ends
    /// with the thread otherwise).
    pub fn stop(&mut self, patience: Duration) {
        self.tx = None;
        let Some(thread) = self.thread.take() else { return };
        let t0 = Instant::now();
        while !thread.is_finished() && t0.elapsed() < patience {
            std::thread::sleep(Duration::from_millis(5));
        }
        if thread.is_finished() {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slow_write_never_blocks_the_sender_and_newer_ones_are_dropped() {
        let mut w = Writer::start("test-writer").unwrap();
        let done = Arc::new(AtomicU64::new(0));
        let t0 = Instant::now();
        for _ in 0..10 {
            let done = done.clone();
            w.send(move || {
                std::thread::sleep(Duration::from_millis(100));
                done.fetch_add(1, Ordering::Relaxed);
            });
        }
        assert!(t0.elapsed() < Duration::from_millis(50), "sending blocked: {:?}", t0.elapsed());
        assert!(w.dropped() >= 8, "dropped {}", w.dropped());
        w.stop(Duration::from_secs(1));
        assert!(done.load(Ordering::Relaxed) <= 2);
    }
}
