//! Time ordering: a bounded reorder window for late and out-of-order measurements.
//!
//! Sensors run at different rates and arrive late and out of order (docs/design.md 3,
//! synchronisation). Items are held until the newest stamp seen (the watermark) is more than the
//! window past them, then released in timestamp order (ties in arrival order). An item older
//! than the last one released cannot be processed in order any more: it is *late*, and
//! [`ReorderBuffer::push`] hands it back so the caller can count and report it.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::time::{Duration, Timestamp};

struct Entry<T> {
    stamp: Timestamp,
    seq: u64,
    item: T,
}

impl<T> PartialEq for Entry<T> {
    fn eq(&self, o: &Self) -> bool {
        (self.stamp, self.seq) == (o.stamp, o.seq)
    }
}
impl<T> Eq for Entry<T> {}
impl<T> PartialOrd for Entry<T> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl<T> Ord for Entry<T> {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        (self.stamp, self.seq).cmp(&(o.stamp, o.seq))
    }
}

/// A bounded reorder window.
///
/// ```
/// use infraloc_core::reorder::ReorderBuffer;
/// use infraloc_core::time::{Duration, Timestamp};
/// let mut buf = ReorderBuffer::new(Duration::from_millis(100));
/// let t = Timestamp::from_nanos;
/// buf.push(t(0), "a").unwrap();
/// buf.push(t(50_000_000), "c").unwrap();
/// buf.push(t(20_000_000), "b").unwrap(); // out of order, inside the window
/// buf.push(t(200_000_000), "d").unwrap(); // watermark moves: a, b, c are due
/// let out: Vec<_> = std::iter::from_fn(|| buf.pop_ready()).map(|(_, x)| x).collect();
/// assert_eq!(out, ["a", "b", "c"]);
/// assert!(buf.push(t(10_000_000), "late").is_err()); // older than what was released
/// ```
pub struct ReorderBuffer<T> {
    window: Duration,
    heap: BinaryHeap<Reverse<Entry<T>>>,
    watermark: Option<Timestamp>,
    last_released: Option<Timestamp>,
    seq: u64,
    capacity: usize,
}

impl<T> ReorderBuffer<T> {
    /// A buffer that holds items for `window` (0 = no reordering) and at most 100 000 items.
    pub fn new(window: Duration) -> Self {
        Self::with_capacity(window, 100_000)
    }

    /// A buffer holding at most `capacity` items: beyond it the oldest item is released early
    /// (memory stays bounded even if one sensor's clock runs far ahead).
    pub fn with_capacity(window: Duration, capacity: usize) -> Self {
        Self {
            window,
            heap: BinaryHeap::new(),
            watermark: None,
            last_released: None,
            seq: 0,
            capacity: capacity.max(1),
        }
    }

    /// Adds an item. Returns it back as `Err((stamp, item))` when it is late: older than an item
    /// already released.
    pub fn push(&mut self, stamp: Timestamp, item: T) -> Result<(), (Timestamp, T)> {
        if self.last_released.is_some_and(|l| stamp < l) {
            return Err((stamp, item));
        }
        self.watermark = Some(self.watermark.map_or(stamp, |w| w.max(stamp)));
        self.seq += 1;
        self.heap.push(Reverse(Entry { stamp, seq: self.seq, item }));
        Ok(())
    }

    /// The next item that is due (its stamp is at least `window` older than the watermark, or
    /// the buffer is over capacity), in timestamp order.
    pub fn pop_ready(&mut self) -> Option<(Timestamp, T)> {
        let due = match (self.heap.peek(), self.watermark) {
            (Some(Reverse(e)), Some(w)) => {
                e.stamp + self.window <= w || self.heap.len() > self.capacity
            }
            _ => false,
        };
        if due { self.pop() } else { None }
    }

    /// Releases the oldest item regardless of the window (end of stream).
    pub fn pop(&mut self) -> Option<(Timestamp, T)> {
        let Reverse(e) = self.heap.pop()?;
        self.last_released = Some(e.stamp);
        Some((e.stamp, e.item))
    }

    /// Items held.
    pub fn len(&self) -> usize {
        self.heap.len()
    }

    /// Whether nothing is held.
    pub fn is_empty(&self) -> bool {
        self.heap.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// Any arrival order whose lateness stays within the window comes out sorted, complete.
        #[test]
        fn jitter_within_window_is_fully_reordered(jitter in prop::collection::vec(0i64..50, 1..200)) {
            let mut buf = ReorderBuffer::new(Duration::from_nanos(60));
            // Item k is sampled at 10k ns and arrives with a delay jitter[k] < window.
            let mut arrivals: Vec<(i64, i64)> = jitter.iter().enumerate()
                .map(|(k, j)| (10 * k as i64 + j, 10 * k as i64)).collect();
            arrivals.sort();
            let mut out = Vec::new();
            for (_, stamp) in arrivals {
                buf.push(Timestamp::from_nanos(stamp), stamp).unwrap();
                while let Some((_, x)) = buf.pop_ready() { out.push(x); }
            }
            while let Some((_, x)) = buf.pop() { out.push(x); }
            let mut sorted = out.clone();
            sorted.sort();
            prop_assert_eq!(out.len(), jitter.len());
            prop_assert_eq!(out, sorted);
        }
    }

    #[test]
    fn capacity_bounds_memory() {
        let mut buf = ReorderBuffer::with_capacity(Duration::from_nanos(i64::MAX / 4), 3);
        for k in 0..10 {
            buf.push(Timestamp::from_nanos(k), k).unwrap();
            while buf.pop_ready().is_some() {}
            assert!(buf.len() <= 3);
        }
    }
}
