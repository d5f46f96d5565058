//! A bounded drop-oldest queue between Zenoh's receive callbacks and a node's loop: a node that
//! falls behind loses its oldest messages (counted), never stalls the publishers or the network
//! (Zenoh's own default for a put, `CongestionControl::Drop`, does the same on the sending side).
//! The queue itself is `infraloc_wire::BoundedQueue`, shared between threads here.

use std::sync::Mutex;

use infraloc_wire::BoundedQueue;
use tokio::sync::Notify;

use crate::error::NodeError;

/// A bounded multi-producer queue that drops its oldest item when full.
#[derive(Debug)]
pub struct DropOldest<T> {
    items: Mutex<BoundedQueue<T>>,
    notify: Notify,
}

impl<T> DropOldest<T> {
    /// A queue holding at most `capacity` items (0 is refused).
    pub fn new(capacity: usize) -> Result<Self, NodeError> {
        Ok(DropOldest { items: Mutex::new(BoundedQueue::new(capacity)?), notify: Notify::new() })
    }

    /// Adds an item, dropping (and counting) the oldest when full.
    pub fn push(&self, item: T) {
        // The dropped item (if any) is counted by the queue.
        drop(self.lock().push(item));
        self.notify.notify_one();
    }

    /// The oldest item, if any, without waiting.
    pub fn try_pop(&self) -> Option<T> {
        self.lock().pop()
    }

    /// The oldest item, waiting for one.
    pub async fn pop(&self) -> T {
        loop {
            if let Some(t) = self.try_pop() {
                return t;
            }
            self.notify.notified().await;
        }
    }

    /// Items dropped so far because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.lock().dropped()
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, BoundedQueue<T>> {
        // A panic while holding the lock cannot leave the deque inconsistent (push / pop are
        // single calls), so a poisoned lock is recovered rather than propagated.
        self.items.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_queue_drops_the_oldest_and_counts() {
        let q = DropOldest::new(3).unwrap();
        for i in 0..5 {
            q.push(i);
        }
        assert_eq!(q.dropped(), 2);
        assert_eq!(q.len(), 3);
        assert_eq!(q.try_pop(), Some(2));
        assert_eq!(q.try_pop(), Some(3));
        assert_eq!(q.try_pop(), Some(4));
        assert_eq!(q.try_pop(), None);
        assert!(DropOldest::<u8>::new(0).is_err());
    }

    #[tokio::test]
    async fn pop_waits_for_a_push() {
        let q = std::sync::Arc::new(DropOldest::new(2).unwrap());
        let q2 = q.clone();
        let h = tokio::spawn(async move { q2.pop().await });
        tokio::task::yield_now().await;
        q.push(7u32);
        assert_eq!(h.await.unwrap(), 7);
    }
}
