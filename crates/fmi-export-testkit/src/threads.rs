//! Checks that instances share nothing across threads, for any model: each FMU crate supplies
//! its own runs.

use std::fmt::Debug;

use fmi_export::instance::Model;
use fmi_export::state::Interface;
use fmi_export::types::Fmi2Status;

use crate::driver::Driver;
use std::sync::Barrier;
use std::thread;

/// Runs `run(i, start)` for `i` in `0..threads` one after the other, then all at once on
/// their own threads (released together through `start`), and asserts that the runs differ
/// from each other (or the comparison would mean nothing) and that each parallel run equals
/// its serial one.
pub fn assert_parallel_runs_equal_serial<T: PartialEq + Debug + Send>(
    threads: usize,
    run: impl Fn(usize, Option<&Barrier>) -> T + Sync,
) {
    let serial: Vec<T> = (0..threads).map(|i| run(i, None)).collect();
    for i in 1..threads {
        assert_ne!(
            serial[i], serial[0],
            "the runs must differ for the comparison to mean anything"
        );
    }
    let start = Barrier::new(threads);
    let parallel: Vec<T> = thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|i| {
                let (start, run) = (&start, &run);
                s.spawn(move || run(i, Some(start)))
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("no panic"))
            .collect()
    });
    for i in 0..threads {
        assert!(
            parallel[i] == serial[i],
            "run {i} differs on its own thread"
        );
    }
}

/// Calls `once` (which makes, uses and frees an instance) `rounds` times on each of
/// `threads` threads at once, and asserts that every call gives what one call on this
/// thread gave first.
pub fn assert_same_on_many_threads<T: PartialEq + Debug + Sync>(
    threads: usize,
    rounds: usize,
    once: impl Fn() -> T + Sync,
) {
    let clean = once();
    thread::scope(|s| {
        for _ in 0..threads {
            s.spawn(|| {
                for _ in 0..rounds {
                    assert_eq!(once(), clean);
                }
            });
        }
    });
}

/// One run of a thread test on `d`: waits at `start` (if given, so that all runs step at once),
/// then `steps` communication steps of `h` from t = 0, each fmi2SetReal of `inputs` to what
/// `next(k, t, y)` gives (`y`: the previous step's outputs, NaN before the first), fmi2DoStep and
/// fmi2GetReal of `outputs`; every 5 000 steps an FMU state round trip, which must change
/// nothing. The output bits of every step.
pub fn recorded_run<M: Model>(
    d: &Driver<M>,
    start: Option<&Barrier>,
    (steps, h): (usize, f64),
    (inputs, outputs): (&[u32], &[u32]),
    mut next: impl FnMut(usize, f64, &[f64]) -> Vec<f64>,
) -> Vec<u64> {
    if let Some(b) = start {
        b.wait();
    }
    let mut bits = Vec::with_capacity(steps * outputs.len());
    let mut y = vec![f64::NAN; outputs.len()];
    for k in 0..steps {
        let t = k as f64 * h;
        let u = next(k, t, &y);
        let st = d.set_step_get((inputs, &u), (t, h), (outputs, &mut y));
        assert_eq!(st, [Fmi2Status::Ok; 3], "step {k}: {:?}", d.log.take());
        bits.extend(y.iter().map(|v| v.to_bits()));
        if k % 5_000 == 4_999 {
            d.round_trip_state();
        }
    }
    bits
}

/// [`assert_same_on_many_threads`] for the simplest life of an instance: instantiated and
/// initialized at its start values, one step of `h` with `inputs` set to `values`, the bits of
/// the `output` read, freed.
pub fn assert_fresh_instances_agree<M: Model>(
    threads: usize,
    rounds: usize,
    (inputs, values): (&[u32], &[f64]),
    h: f64,
    output: u32,
) {
    assert_same_on_many_threads(threads, rounds, || {
        let d = Driver::<M>::initialized(Interface::CoSimulation, |_| {});
        let mut y = [f64::NAN];
        let st = d.set_step_get((inputs, values), (0.0, h), (&[output], &mut y));
        assert_eq!(st, [Fmi2Status::Ok; 3], "{:?}", d.log.take());
        y[0].to_bits()
    });
}

/// The two thread tests of an FMU crate: `run` (a `fn(usize, Option<&Barrier>) -> T`, see
/// [`assert_parallel_runs_equal_serial`]) on eight threads at once equals the serial runs, and
/// fresh instances made, stepped once over `h` with `inputs` set to `values`, and freed on eight
/// threads at once agree on `output` ([`assert_fresh_instances_agree`]).
#[macro_export]
macro_rules! thread_tests {
    ($model:ty, $run:ident, fresh = ($inputs:expr, $values:expr, $h:expr, $output:expr)) => {
        #[test]
        fn eight_instances_on_eight_threads_equal_serial_runs() {
            $crate::threads::assert_parallel_runs_equal_serial(8, $run);
        }

        #[test]
        fn instances_made_and_freed_on_many_threads_at_once() {
            let (inputs, values): (&[u32], &[f64]) = ($inputs, $values);
            $crate::threads::assert_fresh_instances_agree::<$model>(
                8,
                500,
                (inputs, values),
                $h,
                $output,
            );
        }
    };
}
