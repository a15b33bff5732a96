//! The lab's one parallel runner: independent simulation runs spread over the machine's cores,
//! results in order, and one panic policy — a run whose thread panicked is an error naming its
//! case, never a smaller denominator or a silently wrong count.

use crate::error::LabError;

/// Runs `job(i)` for every `i` in `0..n` on at most as many worker threads as the machine has
/// cores, and returns the results in the order of `i`. A panicking job ends the whole run with
/// [`LabError::RunPanicked`] naming it (`case(i)`).
pub fn map<T: Send>(
    n: usize,
    case: impl Fn(usize) -> String,
    job: impl Fn(usize) -> T + Sync,
) -> Result<Vec<T>, LabError> {
    let workers = std::thread::available_parallelism()
        .map_or(2, |c| c.get())
        .min(n)
        .max(1);
    let job = &job;
    // Each worker takes every `workers`-th job; a job that panics stops its worker, which
    // reports which job it was.
    let per_worker: Vec<Result<Vec<(usize, T)>, usize>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                s.spawn(move || {
                    let mut done = Vec::new();
                    for i in (w..n).step_by(workers) {
                        match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| job(i))) {
                            Ok(v) => done.push((i, v)),
                            Err(_) => return Err(i),
                        }
                    }
                    Ok(done)
                })
            })
            .collect();
        handles
            .into_iter()
            .enumerate()
            .map(|(w, h)| h.join().unwrap_or(Err(w)))
            .collect()
    });
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    for r in per_worker {
        let done = r.map_err(|i| LabError::RunPanicked { case: case(i) })?;
        for (i, v) in done {
            out[i] = Some(v);
        }
    }
    out.into_iter()
        .enumerate()
        .map(|(i, v)| v.ok_or_else(|| LabError::RunPanicked { case: case(i) }))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_in_order_and_a_panic_is_an_error_naming_a_case() {
        let v = map(37, |i| format!("case {i}"), |i| i * i).unwrap();
        assert_eq!(v, (0..37).map(|i| i * i).collect::<Vec<_>>());
        let e = map(
            5,
            |i| format!("case {i}"),
            |i| {
                assert!(i != 3, "boom");
                i
            },
        )
        .unwrap_err();
        assert!(matches!(e, LabError::RunPanicked { .. }), "{e:?}");
        assert!(map(0, |i| format!("{i}"), |i| i).unwrap().is_empty());
    }
}
