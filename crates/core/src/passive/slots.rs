//! The sign-offset slot store: which sign's survey error each of the [`SIGN_SLOTS`] offset
//! blocks of the filter state carries.
//!
//! A sign asked for gets its own slot if it has one; otherwise a free slot, else the least
//! recently used one. The sign that held it is marginalised out (dropping its two states is
//! exact marginalisation) and the slot restarts as the new sign's survey error,
//! `N(0, survey_sigma^2 I)`, independent of everything estimated so far.

use crate::gaussian::Gaussian;
use crate::passive::state::{SIGN_SLOTS, STATE_DIM, offset_index};
use crate::time::Timestamp;

/// The sign a sign-offset slot carries.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SignSlot {
    /// Index of the sign in the map.
    sign: usize,
    /// Last time a measurement of the sign was fused or gated.
    last_used: Timestamp,
}

/// Which sign each sign-offset slot of the state carries, and when it was last used.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SignSlots {
    slots: [Option<SignSlot>; SIGN_SLOTS],
}

impl SignSlots {
    /// No slot in use.
    pub fn new() -> Self {
        Self::default()
    }

    /// The slot of the sign with map index `sign`, if the filter carries its survey error.
    pub fn slot_of(&self, sign: usize) -> Option<usize> {
        self.slots.iter().position(|s| s.is_some_and(|s| s.sign == sign))
    }

    /// The state index of the east survey offset of the sign `sign` (the north one follows),
    /// claiming a slot for it at `ts` if it has none (a free one, else the least recently used;
    /// the evicted sign is marginalised and the slot restarts in `est` at
    /// `N(0, survey_var I)`). Marks the sign used at `ts`.
    pub fn claim(
        &mut self,
        sign: usize,
        ts: Timestamp,
        est: &mut Gaussian<STATE_DIM>,
        survey_var: f64,
    ) -> usize {
        let k = self.slot_of(sign).unwrap_or_else(|| {
            let k = self.slots.iter().position(Option::is_none).unwrap_or_else(|| {
                let last =
                    |k: usize| self.slots[k].map_or(Timestamp::from_nanos(0), |s| s.last_used);
                (0..SIGN_SLOTS).min_by_key(|&k| last(k)).unwrap_or(0)
            });
            let i = offset_index(k);
            for j in i..i + 2 {
                est.mean[j] = 0.0;
                est.cov.row_mut(j).fill(0.0);
                est.cov.column_mut(j).fill(0.0);
                est.cov[(j, j)] = survey_var;
            }
            k
        });
        self.slots[k] = Some(SignSlot { sign, last_used: ts });
        offset_index(k)
    }

    /// Frees every slot (the caller restarts the offset states).
    pub fn clear(&mut self) {
        self.slots = [None; SIGN_SLOTS];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::{Matrix, Vector};
    use crate::passive::state::FIRST_SIGN_OFFSET;

    #[test]
    fn a_new_sign_takes_the_least_recently_used_slot_afresh() {
        let var = 0.02f64.powi(2);
        let mut est = Gaussian::new(
            Vector::<STATE_DIM>::zeros(),
            Matrix::<STATE_DIM, STATE_DIM>::identity() * var,
        )
        .unwrap();
        let mut slots = SignSlots::new();
        let at = Timestamp::from_secs_f64;
        let first: Vec<usize> =
            (0..SIGN_SLOTS).map(|s| slots.claim(s, at(s as f64), &mut est, var)).collect();
        // Distinct slots, and asking again returns the same one.
        let mut sorted = first.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), SIGN_SLOTS);
        assert_eq!(slots.claim(1, at(10.0), &mut est, var), first[1]);
        // Give every slot a mean and correlations, as fusion would.
        for i in FIRST_SIGN_OFFSET..STATE_DIM {
            est.mean[i] = 0.01;
            for j in 0..STATE_DIM {
                if i != j {
                    est.cov[(i, j)] = 1e-6;
                    est.cov[(j, i)] = 1e-6;
                }
            }
        }
        // Sign 0 was used longest ago: the new sign takes its slot, with the survey prior and no
        // correlation with anything; the others keep theirs.
        let k = slots.claim(SIGN_SLOTS, at(11.0), &mut est, var);
        assert_eq!(k, first[0]);
        for i in k..k + 2 {
            assert_eq!(est.mean[i], 0.0);
            assert_eq!(est.cov[(i, i)], var);
            for j in (0..STATE_DIM).filter(|&j| j != i) {
                assert_eq!((est.cov[(i, j)], est.cov[(j, i)]), (0.0, 0.0), "({i}, {j})");
            }
        }
        assert_eq!(slots.slot_of(0), None);
        assert_eq!(slots.claim(1, at(12.0), &mut est, var), first[1]);
        assert_eq!(est.mean[first[1]], 0.01);
        // Still a covariance.
        assert!(est.cov.cholesky().is_some());
        slots.clear();
        assert_eq!(slots.slot_of(1), None);
    }
}
