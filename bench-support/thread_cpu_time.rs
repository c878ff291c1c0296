//! A criterion measurement of the benchmark thread's CPU time
//! (`CLOCK_THREAD_CPUTIME_ID`, Linux), shared by the benches of robot-urdf,
//! lpv-model and lpv-sim (each includes this file as `mod cpu` with
//! `#[path]` and `#[macro_use]`): on a shared machine it counts the time the
//! thread ran, not the time it waited. [`wall_and_cpu_main`] is those
//! benches' `main`: each group in wall-clock time and, on Linux, again in
//! thread CPU time.

#[cfg(target_os = "linux")]
pub use linux::ThreadCpuTime;

/// Criterion's `main` for bench functions `f(c, group)`, each given as
/// `f => "group"`: every one runs in wall-clock time (criterion's default,
/// its group named `group`) and, on Linux, in thread CPU time
/// ([`ThreadCpuTime`], `group_cpu`). The bench includes this file as
/// `mod cpu`.
macro_rules! wall_and_cpu_main {
    ($($bench:ident => $group:literal),+ $(,)?) => {
        fn wall(c: &mut criterion::Criterion) {
            $($bench(c, $group);)+
        }

        #[cfg(target_os = "linux")]
        fn cpu_time(c: &mut criterion::Criterion<cpu::ThreadCpuTime>) {
            $($bench(c, concat!($group, "_cpu"));)+
        }

        criterion::criterion_group!(wall_benches, wall);
        #[cfg(target_os = "linux")]
        criterion::criterion_group! {
            name = cpu_benches;
            config = criterion::Criterion::default().with_measurement(cpu::ThreadCpuTime);
            targets = cpu_time
        }
        #[cfg(target_os = "linux")]
        criterion::criterion_main!(wall_benches, cpu_benches);
        #[cfg(not(target_os = "linux"))]
        criterion::criterion_main!(wall_benches);
    };
}

#[cfg(target_os = "linux")]
#[path = "thread_clock.rs"]
mod thread_clock;

#[cfg(target_os = "linux")]
mod linux {
    use criterion::measurement::{Measurement, ValueFormatter};
    use criterion::Throughput;

    /// Thread CPU time in nanoseconds.
    pub struct ThreadCpuTime;

    use super::thread_clock::thread_cpu_ns as now_ns;

    struct Ns;
    impl ValueFormatter for Ns {
        fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
            let (f, unit) = if typical < 1e3 {
                (1.0, "ns")
            } else if typical < 1e6 {
                (1e-3, "µs")
            } else {
                (1e-6, "ms")
            };
            values.iter_mut().for_each(|v| *v *= f);
            unit
        }
        fn scale_throughputs(&self, _: f64, _: &Throughput, values: &mut [f64]) -> &'static str {
            values.iter_mut().for_each(|v| *v = 1e9 / *v);
            "1/s"
        }
        fn scale_for_machines(&self, _: &mut [f64]) -> &'static str {
            "ns"
        }
    }

    impl Measurement for ThreadCpuTime {
        type Intermediate = u64;
        type Value = u64;
        fn start(&self) -> u64 {
            now_ns()
        }
        fn end(&self, i: u64) -> u64 {
            now_ns().saturating_sub(i)
        }
        fn add(&self, a: &u64, b: &u64) -> u64 {
            a + b
        }
        fn zero(&self) -> u64 {
            0
        }
        fn to_f64(&self, v: &u64) -> f64 {
            *v as f64
        }
        fn formatter(&self) -> &dyn ValueFormatter {
            &Ns
        }
    }
}
