//! Who may speak on the ROS 2 graph: one writer per quantity, and nobody but the adapter on the
//! adapter's own topics.
//!
//! A DDS domain merges every writer of a topic into one stream. For a safety monitor that is the
//! hole an attacker (or a forgotten bag replay) walks through: a healthy replay beside faulty
//! wheels averages the fault away; a second writer of `false` on the lock unlocks the robot. So
//! each quantity the monitor reads (each wheel joint, the pose, each transform of the `/tf`
//! chain, the IMU) is bound to the first writer that sends it, and a second writer of the same
//! quantity is an input fault: none of that quantity's samples is forwarded (the daemon goes
//! STALE: locked) until only one writer remains in discovery. A driver that restarts gets a new
//! writer: it is re-bound once discovery has forgotten the old one.
//!
//! This cannot see a lone fake robot (a single writer that is not the robot): only DDS Security
//! can, by granting the topics to the robot's own enclaves.
//!
//! Pure: the caller passes each sample's writer and, from discovery, the writers present.

/// A DDS endpoint's GUID (16 bytes: the participant's prefix, then the entity id).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Default)]
pub struct Guid(pub [u8; 16]);

impl std::fmt::Display for Guid {
    /// `01020304.05060708.090a0b0c.0d0e0f10`: the prefix in three words, then the entity.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, b) in self.0.iter().enumerate() {
            if i > 0 && i % 4 == 0 {
                f.write_str(".")?;
            }
            write!(f, "{b:02x}")?;
        }
        Ok(())
    }
}

/// The most writers remembered per quantity. One more, and the quantity stays stopped until the
/// adapter restarts: a writer it could not remember might still be there.
pub const MAX_RIVALS: usize = 8;

/// One quantity's writer.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
struct Binding {
    bound: Option<Guid>,
    /// Writers other than `bound` that sent this quantity and are still in discovery.
    rivals: Vec<Guid>,
    /// More rivals came than could be remembered: in conflict for good.
    overflow: bool,
}

impl Binding {
    fn in_conflict(&self) -> bool {
        !self.rivals.is_empty() || self.overflow
    }
}

/// What to do with one sample of a quantity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Admit {
    /// From the bound writer, no rival: forward it.
    Forward,
    /// This quantity has more than one writer: not forwarded.
    Conflict,
    /// As `Conflict`, and this sample's writer is new to the quantity (log it once).
    NewConflict,
}

/// A change [`Quantities::prune`] found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Change {
    /// The quantity has one writer again (re-bound to it when its old writer left).
    Resolved {
        /// The quantity's name.
        quantity: String,
        /// Its writer now.
        writer: Guid,
    },
    /// The bound writer left discovery with no rival: the next writer to send is bound.
    Released {
        /// The quantity's name.
        quantity: String,
        /// The writer that left.
        writer: Guid,
    },
}

/// The quantities of the inputs and who writes them.
#[derive(Clone, Debug, Default)]
pub struct Quantities {
    names: Vec<String>,
    bindings: Vec<Binding>,
    /// The most quantities held (for the `/tf` edges, which come from the graph).
    cap: usize,
}

impl Quantities {
    /// Room for at most `cap` quantities.
    pub fn with_capacity(cap: usize) -> Self {
        Quantities {
            names: Vec::with_capacity(cap),
            bindings: Vec::with_capacity(cap),
            cap,
        }
    }

    /// The index of the quantity `name`, added when new (`None`: no room left; the caller
    /// treats the sample as not admitted).
    pub fn index(&mut self, name: &str) -> Option<usize> {
        if let Some(i) = self.names.iter().position(|n| n == name) {
            return Some(i);
        }
        if self.names.len() >= self.cap {
            return None;
        }
        self.names.push(name.to_string());
        self.bindings.push(Binding::default());
        Some(self.names.len() - 1)
    }

    /// A sample of quantity `q` from `writer`.
    pub fn admit(&mut self, q: usize, writer: Guid) -> Admit {
        let Some(b) = self.bindings.get_mut(q) else {
            return Admit::Conflict;
        };
        match b.bound {
            None if !b.in_conflict() => {
                b.bound = Some(writer);
                Admit::Forward
            }
            Some(w) if w == writer && !b.in_conflict() => Admit::Forward,
            Some(w) if w == writer => Admit::Conflict,
            _ if b.rivals.contains(&writer) => Admit::Conflict,
            _ if b.rivals.len() < MAX_RIVALS => {
                b.rivals.push(writer);
                Admit::NewConflict
            }
            _ => {
                let new = !b.overflow;
                b.overflow = true;
                if new {
                    Admit::NewConflict
                } else {
                    Admit::Conflict
                }
            }
        }
    }

    /// Forgets the writers that are no longer in discovery (`present(w)` false): a quantity
    /// left with one writer is bound to it again.
    pub fn prune(&mut self, present: impl Fn(&Guid) -> bool, changes: &mut Vec<Change>) {
        for (name, b) in self.names.iter().zip(self.bindings.iter_mut()) {
            let had_conflict = b.in_conflict();
            b.rivals.retain(|w| present(w));
            let bound_gone = b.bound.is_some_and(|w| !present(&w));
            if bound_gone {
                let old = b.bound.take();
                if !b.rivals.is_empty() {
                    b.bound = Some(b.rivals.remove(0));
                } else if let Some(w) = old {
                    changes.push(Change::Released {
                        quantity: name.clone(),
                        writer: w,
                    });
                }
            }
            if had_conflict && !b.in_conflict() {
                if let Some(w) = b.bound {
                    changes.push(Change::Resolved {
                        quantity: name.clone(),
                        writer: w,
                    });
                }
            }
        }
    }

    /// Whether quantity `q` has more than one writer now.
    pub fn in_conflict(&self, q: usize) -> bool {
        self.bindings.get(q).is_some_and(Binding::in_conflict)
    }

    /// Each quantity with more than one writer, with its writers (the bound one first).
    pub fn conflicts(&self) -> impl Iterator<Item = (&str, Vec<Guid>)> + '_ {
        self.names
            .iter()
            .zip(&self.bindings)
            .filter(|(_, b)| b.in_conflict())
            .map(|(n, b)| {
                let mut w: Vec<Guid> = b.bound.into_iter().collect();
                w.extend(b.rivals.iter().copied());
                (n.as_str(), w)
            })
    }

    /// The name of quantity `q`.
    pub fn name(&self, q: usize) -> Option<&str> {
        self.names.get(q).map(|s| s.as_str())
    }

    /// The writers of quantity `q` known now (the bound one first).
    pub fn writers(&self, q: usize) -> Vec<Guid> {
        self.bindings.get(q).map_or_else(Vec::new, |b| {
            let mut w: Vec<Guid> = b.bound.into_iter().collect();
            w.extend(b.rivals.iter().copied());
            w
        })
    }

    /// The writer bound to quantity `name`, if any.
    pub fn writer_of(&self, name: &str) -> Option<Guid> {
        let i = self.names.iter().position(|n| n == name)?;
        self.bindings[i].bound
    }
}

/// Writers on a topic the adapter alone publishes (its lock, its reset replies).
#[derive(Clone, Debug, Default)]
pub struct OwnTopic {
    /// The ROS 2 topic name.
    pub topic: String,
    /// Writers found there that are not the adapter's, as of the last discovery pass.
    pub foreign: Vec<Guid>,
}

impl OwnTopic {
    /// A topic of the adapter's.
    pub fn new(topic: &str) -> Self {
        OwnTopic {
            topic: topic.to_string(),
            foreign: Vec::new(),
        }
    }

    /// The writers of the topic now (from discovery) minus `own`; returns those that are new
    /// since the last pass (to log once each).
    pub fn update(&mut self, writers: &[Guid], own: &[Guid]) -> Vec<Guid> {
        let now: Vec<Guid> = writers
            .iter()
            .copied()
            .filter(|w| !own.contains(w))
            .take(MAX_RIVALS)
            .collect();
        let new = now
            .iter()
            .copied()
            .filter(|w| !self.foreign.contains(w))
            .collect();
        self.foreign = now;
        new
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(n: u8) -> Guid {
        let mut b = [0u8; 16];
        b[0] = n;
        b[15] = 0x03;
        Guid(b)
    }

    #[test]
    fn the_first_writer_is_bound_and_a_second_is_a_conflict_for_both() {
        let mut q = Quantities::with_capacity(4);
        let wheel = q.index("wheel joint a").unwrap();
        let arm = q.index("arm joint").unwrap();
        assert_eq!(q.admit(wheel, g(1)), Admit::Forward);
        assert_eq!(q.admit(wheel, g(1)), Admit::Forward);
        // Another writer of another quantity is fine.
        assert_eq!(q.admit(arm, g(2)), Admit::Forward);
        // The same writer's second sample of the quantity it rivals is not new.
        assert_eq!(q.admit(wheel, g(2)), Admit::NewConflict);
        assert_eq!(q.admit(wheel, g(2)), Admit::Conflict);
        // The bound writer's own samples stop too.
        assert_eq!(q.admit(wheel, g(1)), Admit::Conflict);
        assert!(q.in_conflict(wheel));
        assert!(!q.in_conflict(arm));
        let c: Vec<_> = q.conflicts().collect();
        assert_eq!(c, vec![("wheel joint a", vec![g(1), g(2)])]);
    }

    #[test]
    fn a_conflict_lasts_until_one_writer_remains_in_discovery() {
        let mut q = Quantities::with_capacity(4);
        let p = q.index("pose").unwrap();
        q.admit(p, g(1));
        q.admit(p, g(2));
        let mut ch = Vec::new();
        // Both present: nothing changes, however long.
        q.prune(|_| true, &mut ch);
        assert!(ch.is_empty() && q.in_conflict(p));
        // The rival leaves: the bound writer is the only one, forwarded again.
        q.prune(|w| *w == g(1), &mut ch);
        assert_eq!(
            ch,
            vec![Change::Resolved {
                quantity: "pose".into(),
                writer: g(1)
            }]
        );
        assert_eq!(q.admit(p, g(1)), Admit::Forward);
    }

    #[test]
    fn a_restarted_driver_is_rebound_once_the_old_writer_is_gone() {
        let mut q = Quantities::with_capacity(4);
        let p = q.index("imu").unwrap();
        q.admit(p, g(1));
        // The new writer speaks while the old one is still in discovery: a change of writer.
        assert_eq!(q.admit(p, g(2)), Admit::NewConflict);
        let mut ch = Vec::new();
        q.prune(|w| *w == g(2), &mut ch);
        assert_eq!(q.writer_of("imu"), Some(g(2)));
        assert_eq!(q.admit(p, g(2)), Admit::Forward);
        // The old one, gone before the new one spoke: released, and the next writer bound.
        ch.clear();
        q.prune(|_| false, &mut ch);
        assert!(matches!(ch[0], Change::Released { .. }));
        assert_eq!(q.admit(p, g(3)), Admit::Forward);
    }

    #[test]
    fn quantities_and_rivals_are_bounded() {
        let mut q = Quantities::with_capacity(2);
        assert!(q.index("a").is_some() && q.index("b").is_some());
        assert_eq!(q.index("c"), None);
        assert_eq!(q.index("a"), Some(0));
        q.admit(0, g(0));
        for n in 1..40 {
            q.admit(0, g(n));
        }
        assert_eq!(q.conflicts().next().unwrap().1.len(), MAX_RIVALS + 1);
        assert_eq!(q.admit(7, g(1)), Admit::Conflict);
        // Beyond what it remembers, a conflict lasts: even with every remembered writer gone
        // (an unremembered one may still be there).
        let mut ch = Vec::new();
        q.prune(|w| *w == g(0), &mut ch);
        assert!(q.in_conflict(0));
        assert_eq!(q.admit(0, g(0)), Admit::Conflict);
    }

    proptest::proptest! {
        /// Whatever writers send and discovery says, a sample is forwarded only from a writer
        /// that, among those that sent the quantity and are still in discovery, is alone.
        #[test]
        fn a_sample_is_forwarded_only_from_a_writer_that_is_alone(
            steps in proptest::collection::vec(
                (0u8..2, 0u8..12, proptest::bool::weighted(0.1), 0u16..4096),
                1..400,
            )
        ) {
            let mut q = Quantities::with_capacity(3);
            for n in 0..3 {
                q.index(&format!("q{n}"));
            }
            // The reference: who sent each quantity and has not left discovery since.
            let mut seen: Vec<std::collections::BTreeSet<u8>> = vec![Default::default(); 3];
            let mut ch = Vec::new();
            for (quantity, writer, prune, present) in steps {
                let qi = quantity as usize;
                if prune {
                    let here = |w: &Guid| present & (1 << (w.0[0] % 12)) != 0;
                    q.prune(here, &mut ch);
                    for s in &mut seen {
                        s.retain(|w| present & (1 << w) != 0);
                    }
                    continue;
                }
                let forwarded = q.admit(qi, g(writer)) == Admit::Forward;
                if forwarded {
                    proptest::prop_assert!(
                        seen[qi].iter().all(|w| *w == writer),
                        "{writer} forwarded while {:?} are still there", seen[qi]
                    );
                }
                seen[qi].insert(writer);
            }
        }
    }

    #[test]
    fn foreign_writers_on_an_own_topic_are_reported_once_each() {
        let mut t = OwnTopic::new("/faultmon/lock");
        assert!(t.update(&[g(1)], &[g(1)]).is_empty());
        assert_eq!(t.update(&[g(1), g(9)], &[g(1)]), vec![g(9)]);
        assert!(t.update(&[g(1), g(9)], &[g(1)]).is_empty());
        assert_eq!(t.foreign, vec![g(9)]);
        t.update(&[g(1)], &[g(1)]);
        assert!(t.foreign.is_empty());
    }

    #[test]
    fn guids_print_as_words() {
        assert_eq!(g(0xab).to_string(), "ab000000.00000000.00000000.00000003");
    }
}
