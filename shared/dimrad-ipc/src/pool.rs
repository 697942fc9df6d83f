//! The buffers of a copying subscriber: a fixed set of heap frames made at
//! start-up, lent to the caller one [`PooledFrame`] at a time and taken
//! back when it is dropped.

use std::sync::Arc;

use crossbeam_queue::ArrayQueue;

use crate::payload::Payload;

/// A zeroed frame on the heap (payloads are up to 256 KiB: never on the
/// stack).
pub(crate) fn zeroed_frame<T: Payload>() -> Box<T> {
    bytemuck::zeroed_box()
}

/// The free buffers of one subscriber.
pub(crate) type FreeFrames<T> = Arc<ArrayQueue<Box<T>>>;

/// `count` zeroed buffers, all free.
pub(crate) fn free_frames<T: Payload>(count: usize) -> FreeFrames<T> {
    let free = Arc::new(ArrayQueue::new(count));
    for _ in 0..count {
        // The queue has room for `count`: never full here.
        let _ = free.push(zeroed_frame::<T>());
    }
    free
}

/// A received frame in one of a subscriber's buffers; the buffer returns
/// to the subscriber when this is dropped.
pub(crate) struct PooledFrame<T: Payload> {
    frame: Option<Box<T>>,
    free: FreeFrames<T>,
}

impl<T: Payload> PooledFrame<T> {
    /// Lends `frame`, which goes back to `free` when dropped.
    pub(crate) fn new(frame: Box<T>, free: &FreeFrames<T>) -> Self {
        Self {
            frame: Some(frame),
            free: Arc::clone(free),
        }
    }
}

impl<T: Payload> core::ops::Deref for PooledFrame<T> {
    type Target = T;

    fn deref(&self) -> &T {
        // Only `drop` takes the frame out.
        self.frame.as_deref().unwrap_or_else(|| unreachable!())
    }
}

impl<T: Payload> Drop for PooledFrame<T> {
    fn drop(&mut self) {
        if let Some(frame) = self.frame.take() {
            // The queue holds every buffer the subscriber made: never full.
            let _ = self.free.push(frame);
        }
    }
}

impl<T: Payload> core::fmt::Debug for PooledFrame<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PooledFrame")
            .field("header", self.header())
            .finish()
    }
}
