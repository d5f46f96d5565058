//! A bounded drop-oldest queue: a slow consumer must never stall its producer. When the queue
//! is full, [`BoundedQueue::push`] drops the oldest item and counts it, so the consumer always
//! gets the newest data and the counter says how much it missed.
//!
//! It is a plain single-owner value (not a channel, not async): the node crate puts it behind
//! its own lock or task.
//!
//! ```
//! use infraloc_wire::BoundedQueue;
//! let mut q = BoundedQueue::new(2).unwrap();
//! q.push(1);
//! q.push(2);
//! assert_eq!(q.push(3), Some(1)); // full: the oldest goes
//! assert_eq!(q.dropped(), 1);
//! assert_eq!(q.pop(), Some(2));
//! assert_eq!(q.pop(), Some(3));
//! assert_eq!(q.pop(), None);
//! ```

use std::collections::VecDeque;

use crate::error::WireError;

/// A FIFO of at most `capacity` items that drops its oldest item when full.
#[derive(Debug, Clone)]
pub struct BoundedQueue<T> {
    items: VecDeque<T>,
    capacity: usize,
    dropped: u64,
}

impl<T> BoundedQueue<T> {
    /// An empty queue of `capacity` items (at least 1).
    pub fn new(capacity: usize) -> Result<Self, WireError> {
        if capacity == 0 {
            return Err(WireError::field("capacity", "a queue must hold at least one item"));
        }
        Ok(BoundedQueue { items: VecDeque::with_capacity(capacity), capacity, dropped: 0 })
    }

    /// Appends `item`; when the queue was full, drops the oldest item, counts it and returns it.
    pub fn push(&mut self, item: T) -> Option<T> {
        let evicted = if self.items.len() >= self.capacity {
            self.dropped = self.dropped.saturating_add(1);
            self.items.pop_front()
        } else {
            None
        };
        self.items.push_back(item);
        evicted
    }

    /// Takes the oldest item.
    pub fn pop(&mut self) -> Option<T> {
        self.items.pop_front()
    }

    /// Takes every item, oldest first.
    pub fn drain(&mut self) -> impl Iterator<Item = T> + '_ {
        self.items.drain(..)
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.items.len()
    }

    /// Whether no item waits.
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }

    /// The most items it holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Items dropped because the queue was full, since it was made.
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_capacity_is_refused() {
        assert!(BoundedQueue::<u8>::new(0).is_err());
    }

    #[test]
    fn a_producer_far_ahead_keeps_the_newest_and_counts_the_rest() {
        let mut q = BoundedQueue::new(8).unwrap();
        for i in 0..1000u32 {
            q.push(i);
            assert!(q.len() <= 8);
        }
        assert_eq!(q.dropped(), 992);
        assert_eq!(q.drain().collect::<Vec<_>>(), (992..1000).collect::<Vec<_>>());
        assert!(q.is_empty());
    }
}
