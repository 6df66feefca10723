/*!
Asynchronous readback: two staging buffers, each mapped once the copies into it have run, so
a consumer polls without ever stalling the stepping. Each copy carries its caller's tag (the
state's step and time; a cloud's request), which comes back with the bytes.
*/

use std::sync::{Arc, Mutex};

use crate::error::SimError;

#[derive(Clone, Debug, PartialEq)]
enum MapState {
    Free,
    Pending,
    Ready,
    Failed(String),
}

struct Slot<T> {
    buffer: Option<wgpu::Buffer>,
    state: Arc<Mutex<MapState>>,
    /// Bytes mapped, and what the copy was asked with.
    size: u64,
    tag: Option<T>,
    seq: u64,
}

/// Two readback buffers and what is in them.
pub struct Slots<T> {
    slots: [Slot<T>; 2],
    seq: u64,
}

fn poisoned<E>(_: E) -> SimError {
    SimError::Gpu("readback state poisoned".into())
}

impl<T> Default for Slots<T> {
    fn default() -> Self {
        let slot = || Slot { buffer: None, state: Arc::new(Mutex::new(MapState::Free)), size: 0, tag: None, seq: 0 };
        Self { slots: [slot(), slot()], seq: 0 }
    }
}

impl<T> Slots<T> {
    /// A free slot and its staging buffer of at least `size` bytes (made or grown here), or
    /// `None` while both are on their way.
    pub fn free(&mut self, device: &wgpu::Device, size: u64) -> Option<(usize, wgpu::Buffer)> {
        let k = self.slots.iter().position(|s| s.state.lock().map(|s| *s == MapState::Free).unwrap_or(false))?;
        let slot = &mut self.slots[k];
        if slot.buffer.as_ref().is_none_or(|b| b.size() < size) {
            slot.buffer = Some(staging(device, size));
        }
        slot.buffer.clone().map(|b| (k, b))
    }

    /// Maps slot `k`'s first `size` bytes once the copies submitted into it have run; `tag`
    /// comes back with them.
    pub fn start(&mut self, k: usize, size: u64, tag: T) -> Result<(), SimError> {
        self.seq += 1;
        let slot = &mut self.slots[k];
        let buffer = slot.buffer.as_ref().ok_or_else(|| SimError::Gpu("no staging buffer".into()))?;
        let st = slot.state.clone();
        *st.lock().map_err(poisoned)? = MapState::Pending;
        buffer.map_async(wgpu::MapMode::Read, ..size, move |r| {
            if let Ok(mut s) = st.lock() {
                *s = match r {
                    Ok(()) => MapState::Ready,
                    Err(e) => MapState::Failed(e.to_string()),
                };
            }
        });
        (slot.size, slot.tag, slot.seq) = (size, Some(tag), self.seq);
        Ok(())
    }

    /// The oldest finished copy given to `read` (its mapped bytes and its tag), its slot free
    /// again; `None` while none is. Call after a `device.poll`.
    pub fn take<R>(&mut self, read: impl FnOnce(&[u8], T) -> R) -> Result<Option<R>, SimError> {
        let mut best: Option<usize> = None;
        for (k, s) in self.slots.iter().enumerate() {
            let state = s.state.lock().map_err(poisoned)?.clone();
            match state {
                MapState::Ready if best.is_none_or(|b| self.slots[b].seq > s.seq) => best = Some(k),
                MapState::Failed(e) => {
                    *s.state.lock().map_err(poisoned)? = MapState::Free;
                    return Err(SimError::Gpu(format!("readback failed: {e}")));
                }
                _ => {}
            }
        }
        let Some(k) = best else { return Ok(None) };
        let slot = &mut self.slots[k];
        let (buffer, tag) = (slot.buffer.as_ref(), slot.tag.take());
        let (Some(buffer), Some(tag)) = (buffer, tag) else { return Err(SimError::Gpu("readback slot without a buffer".into())) };
        let out = {
            let bytes = buffer.get_mapped_range(..slot.size).map_err(|e| SimError::Gpu(e.to_string()))?;
            read(&bytes, tag)
        };
        buffer.unmap();
        *slot.state.lock().map_err(poisoned)? = MapState::Free;
        Ok(Some(out))
    }

    /// Forgets both (a new state was loaded; what was on its way is of the old one).
    pub fn clear(&mut self) {
        // A fresh state each: a map still on its way reports into the old one.
        for s in &mut self.slots {
            (s.buffer, s.tag, s.state) = (None, None, Arc::new(Mutex::new(MapState::Free)));
        }
    }
}

/// The little-endian u32 at byte `at` of read-back bytes.
pub fn u32_at(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([0, 1, 2, 3].map(|k| bytes[at + k]))
}

/// A MAP_READ buffer for copies out of the GPU.
pub fn staging(device: &wgpu::Device, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}
