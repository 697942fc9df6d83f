//! The schedule driven by a simulated loop and clock: frames and IMU
//! samples arrive at given times, the loop wakes on an arrival or when its
//! wait plan runs out, as the worker's loop does, without processes.

use std::collections::VecDeque;

use dimrad_core::imu::ImuSample;
use proptest::prelude::*;

use super::*;

const FRAME_PERIOD_US: u64 = 100_000;
const IMU_PERIOD_US: u64 = 5_000;
const TIMEOUT: Duration = Duration::from_millis(50);
const HOLD: Duration = Duration::from_millis(300);
/// Sensor time 0 on the simulated CLOCK_MONOTONIC.
const START: MonoTime = MonoTime::from_ns(1_000_000_000);

fn settings(strategy: WaitStrategy, imu_queue_capacity: usize) -> ScheduleSettings {
    ScheduleSettings {
        strategy,
        spin: Duration::from_micros(200),
        wake_before: Duration::from_micros(500),
        frame_period: Duration::from_micros(FRAME_PERIOD_US),
        imu_timeout: TIMEOUT,
        max_hold: HOLD,
        imu_queue_capacity,
    }
}

fn at_us(us: u64) -> MonoTime {
    START + Duration::from_micros(us)
}

fn seconds(us: u64) -> f64 {
    us as f64 * 1e-6
}

/// The samples a chain was given, in the order given.
#[derive(Debug, Default)]
struct Recorder {
    t_s: Vec<f64>,
}

impl ImuSink for Recorder {
    fn take_imu(&mut self, sample: &ImuSample) {
        self.t_s.push(sample.t_s);
    }
}

fn queued(t_us: u64) -> QueuedSample {
    QueuedSample {
        sample: ImuSample {
            t_s: seconds(t_us),
            accel_mps2: [0.0, 0.0, 9.81],
            gyro_radps: [0.0; 3],
        },
        index: t_us / IMU_PERIOD_US,
        t_ns: t_us * 1_000,
    }
}

/// What arrives: a sample or a frame, taken at `t_us` of sensor time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Input {
    Imu,
    Frame,
}

#[derive(Debug, Clone, Copy)]
struct Arrival {
    at: MonoTime,
    input: Input,
    t_us: u64,
}

/// One stream's arrivals: taken at `times_us`, each arriving its delay
/// later but never before the one before it (one publisher, in order).
fn stream(input: Input, times_us: &[u64], delays_us: &[u64]) -> Vec<Arrival> {
    let mut last = START;
    times_us
        .iter()
        .zip(delays_us.iter().cycle())
        .map(|(&t_us, &delay_us)| {
            last = last.max(at_us(t_us + delay_us));
            Arrival {
                at: last,
                input,
                t_us,
            }
        })
        .collect()
}

/// Both streams merged in arrival order.
fn merged(imu: Vec<Arrival>, frames: Vec<Arrival>) -> Vec<Arrival> {
    let mut all = imu;
    all.extend(frames);
    all.sort_by_key(|arrival| arrival.at);
    all
}

/// A frame as the simulated loop held it.
#[derive(Debug)]
struct Held {
    index: usize,
    arrived: MonoTime,
}

/// One frame as the simulated loop ran it.
#[derive(Debug)]
struct Run {
    index: usize,
    t_s: f64,
    waited_for_imu: bool,
    arrived: MonoTime,
    ran: MonoTime,
    /// Samples the chain had been given when the frame ran.
    imu_seen: usize,
}

#[derive(Debug)]
struct Outcome {
    runs: Vec<Run>,
    fed_t_s: Vec<f64>,
    reports: Vec<(MonoTime, TurnReport)>,
    fed_early: u64,
    deadline_misses: u64,
}

/// The worker's loop on `arrivals` (in arrival order) until `end`: each
/// turn takes the samples, then the frames, that have arrived, runs what is
/// ready and waits as planned; an arrival ends a wait early, a poll window
/// ends at an arrival or its end.
fn simulate(schedule_settings: ScheduleSettings, arrivals: &[Arrival], end: MonoTime) -> Outcome {
    let mut schedule = Schedule::<Held>::new(schedule_settings, START);
    let mut chain = Recorder::default();
    let mut radar = VecDeque::new();
    let mut runs = Vec::new();
    let mut reports = Vec::new();
    let mut frame_times_us = Vec::new();
    let mut next = 0;
    let mut now = START;
    loop {
        while let Some(arrival) = arrivals.get(next).filter(|a| a.at <= now) {
            match arrival.input {
                Input::Imu => schedule.on_imu_sample(queued(arrival.t_us), now, &mut chain),
                Input::Frame => {
                    radar.push_back((frame_times_us.len(), *arrival));
                    frame_times_us.push(arrival.t_us);
                }
            }
            next += 1;
        }
        loop {
            if schedule.wants_frame() {
                if let Some((index, arrival)) = radar.pop_front() {
                    let held = Held {
                        index,
                        arrived: arrival.at,
                    };
                    schedule.on_frame(held, seconds(arrival.t_us), now);
                }
            }
            let Some(ready) = schedule.next_frame(now, &mut chain) else {
                break;
            };
            // The reader published the frame when it arrived.
            schedule.on_reader_published(ready.frame.arrived);
            runs.push(Run {
                index: ready.frame.index,
                t_s: ready.t_s,
                waited_for_imu: ready.waited_for_imu,
                arrived: ready.frame.arrived,
                ran: now,
                imu_seen: chain.t_s.len(),
            });
        }
        reports.push((now, schedule.end_turn(now)));
        if now >= end {
            break;
        }
        let plan = schedule.plan_wait(now);
        let arrival = arrivals.get(next).map(|a| a.at);
        let timeout_at = now + plan.block_for;
        now = match (arrival, plan.poll) {
            (Some(at), _) if at <= timeout_at => at,
            (_, Some(window)) if timeout_at >= window.from => match arrival {
                Some(at) if at <= window.until => at,
                _ => window.until.max(timeout_at),
            },
            _ => timeout_at,
        }
        .min(end);
    }
    Outcome {
        runs,
        fed_t_s: chain.t_s,
        reports,
        fed_early: schedule.imu_fed_early(),
        deadline_misses: schedule.radar_deadline_misses(),
    }
}

/// Frames every period from `offset_us`, `count` of them.
fn frame_times(offset_us: u64, count: usize) -> Vec<u64> {
    (0..count as u64)
        .map(|k| offset_us + k * FRAME_PERIOD_US)
        .collect()
}

/// IMU samples every 5 ms from `phase_us` up to (not including) `end_us`.
fn imu_times(phase_us: u64, end_us: u64) -> Vec<u64> {
    (phase_us..end_us).step_by(IMU_PERIOD_US as usize).collect()
}

/// The checks every run must pass: each frame once, in order; each
/// sample given once, in time order; no frame sees a sample taken after
/// it; a frame that waited for its IMU sees exactly the samples taken at
/// or before it, and runs as soon as the first of its time or later and
/// the frame itself are there.
fn check_the_imu_rule(
    outcome: &Outcome,
    imu_us: &[u64],
    imu: &[Arrival],
    frames: usize,
) -> Result<(), TestCaseError> {
    prop_assert_eq!(outcome.runs.len(), frames);
    prop_assert!(outcome.fed_t_s.windows(2).all(|w| w[0] < w[1]));
    prop_assert_eq!(outcome.fed_early, 0);
    let mut previous_ran = START;
    for (k, run) in outcome.runs.iter().enumerate() {
        prop_assert_eq!(run.index, k);
        let taken_at_or_before = imu_us.iter().filter(|&&t| seconds(t) <= run.t_s).count();
        prop_assert!(run.imu_seen <= taken_at_or_before, "{:?}", run);
        if run.waited_for_imu {
            prop_assert_eq!(run.imu_seen, taken_at_or_before, "{:?}", run);
            let reaching = imu
                .iter()
                .find(|a| seconds(a.t_us) >= run.t_s)
                .map(|a| a.at)
                .expect("a frame that waited has a sample of its time or later");
            let ready = run.arrived.max(previous_ran).max(reaching);
            prop_assert_eq!(run.ran, ready, "{:?}", run);
        }
        // Never held beyond the hold limit (and a wait's 1 ms floor).
        let taken = run.arrived.max(previous_ran);
        prop_assert!(
            run.ran.saturating_duration_since(taken) <= HOLD + MIN_WAIT,
            "{:?}",
            run
        );
        previous_ran = run.ran;
    }
    Ok(())
}

/// Frame offsets on the IMU's 5 ms grid half of the time: frames taken
/// at the very time of a sample.
fn any_frame_offset_us() -> impl Strategy<Value = u64> {
    prop_oneof![
        (0u64..20).prop_map(|k| k * IMU_PERIOD_US),
        0u64..FRAME_PERIOD_US
    ]
}

fn any_imu_phase_us() -> impl Strategy<Value = u64> {
    prop_oneof![Just(0u64), 0u64..IMU_PERIOD_US]
}

fn any_strategy() -> impl Strategy<Value = WaitStrategy> {
    prop_oneof![Just(WaitStrategy::Event), Just(WaitStrategy::TimeTriggered)]
}

proptest! {
    /// An IMU that keeps sending, each sample late by up to 30 ms, and
    /// frames late by up to 150 ms: every frame waits for its IMU and sees
    /// exactly the samples taken at or before it, whichever stream comes
    /// first.
    #[test]
    fn a_frame_at_t_sees_exactly_the_imu_samples_taken_at_or_before_t(
        strategy in any_strategy(),
        frames in 1usize..12,
        frame_offset_us in any_frame_offset_us(),
        imu_phase_us in any_imu_phase_us(),
        frame_delays_us in proptest::collection::vec(0u64..150_000, 1..12),
        imu_delays_us in proptest::collection::vec(0u64..30_000, 1..40),
    ) {
        let frame_us = frame_times(frame_offset_us, frames);
        let last_frame_us = frame_us[frames - 1];
        let imu_us = imu_times(imu_phase_us, last_frame_us + 2 * IMU_PERIOD_US);
        let imu = stream(Input::Imu, &imu_us, &imu_delays_us);
        let radar = stream(Input::Frame, &frame_us, &frame_delays_us);
        let arrivals = merged(imu.clone(), radar);
        let end = at_us(last_frame_us + 2_000_000);
        let outcome = simulate(settings(strategy, 1024), &arrivals, end);
        check_the_imu_rule(&outcome, &imu_us, &imu, frames)?;
        prop_assert!(outcome.runs.iter().all(|run| run.waited_for_imu), "{:?}", outcome.runs);
        prop_assert!(outcome.reports.iter().all(|(_, r)| r.imu_silence.is_none()));
    }

    /// An IMU late by up to 200 ms that may stop for good: frames that
    /// waited still see exactly their samples, the others never a later
    /// one, and none is held beyond its limits.
    #[test]
    fn a_late_or_stopping_imu_never_gives_a_frame_a_later_sample(
        strategy in any_strategy(),
        frames in 1usize..12,
        frame_offset_us in any_frame_offset_us(),
        imu_phase_us in any_imu_phase_us(),
        imu_stop_us in 0u64..1_400_000,
        frame_delays_us in proptest::collection::vec(0u64..150_000, 1..12),
        imu_delays_us in proptest::collection::vec(0u64..200_000, 1..40),
    ) {
        let frame_us = frame_times(frame_offset_us, frames);
        let imu_us = imu_times(imu_phase_us, imu_stop_us);
        let imu = stream(Input::Imu, &imu_us, &imu_delays_us);
        let radar = stream(Input::Frame, &frame_us, &frame_delays_us);
        let arrivals = merged(imu.clone(), radar);
        let end = at_us(frame_us[frames - 1] + 2_000_000);
        let outcome = simulate(settings(strategy, 1024), &arrivals, end);
        check_the_imu_rule(&outcome, &imu_us, &imu, frames)?;
    }

    /// How the loop waits changes when it wakes, not what runs: both
    /// strategies run the same frames, at the same times, with the same
    /// samples.
    #[test]
    fn both_strategies_run_the_same_frames_with_the_same_samples(
        frames in 1usize..12,
        imu_stop_us in 0u64..1_400_000,
        frame_delays_us in proptest::collection::vec(0u64..150_000, 1..12),
        imu_delays_us in proptest::collection::vec(0u64..100_000, 1..40),
    ) {
        let frame_us = frame_times(0, frames);
        let imu_us = imu_times(0, imu_stop_us);
        let arrivals = merged(
            stream(Input::Imu, &imu_us, &imu_delays_us),
            stream(Input::Frame, &frame_us, &frame_delays_us),
        );
        let end = at_us(frame_us[frames - 1] + 2_000_000);
        let event = simulate(settings(WaitStrategy::Event, 1024), &arrivals, end);
        let timed = simulate(settings(WaitStrategy::TimeTriggered, 1024), &arrivals, end);
        let key = |o: &Outcome| {
            o.runs
                .iter()
                .map(|r| (r.index, r.ran, r.imu_seen, r.waited_for_imu))
                .collect::<Vec<_>>()
        };
        prop_assert_eq!(key(&event), key(&timed));
    }
}

/// Frames every 100 ms and an IMU every 5 ms, both arriving on time.
fn steady(frames: usize, imu_us: &[u64]) -> (Vec<Arrival>, Vec<Arrival>) {
    let imu = stream(Input::Imu, imu_us, &[0]);
    let arrivals = merged(
        imu.clone(),
        stream(Input::Frame, &frame_times(0, frames), &[0]),
    );
    (imu, arrivals)
}

#[test]
fn an_imu_that_stops_costs_one_frame_the_timeout_and_the_others_none() {
    // Samples up to 0.995 s, none from 1 s to 1.5 s, then again.
    let mut imu_us = imu_times(0, 1_000_000);
    imu_us.extend(imu_times(1_500_000, 2_000_000));
    let (imu, arrivals) = steady(20, &imu_us);
    let outcome = simulate(
        settings(WaitStrategy::TimeTriggered, 1024),
        &arrivals,
        at_us(2_500_000),
    );
    check_the_imu_rule(&outcome, &imu_us, &imu, 20).unwrap();
    for run in &outcome.runs {
        let t_us = (run.t_s * 1e6).round() as u64;
        let (ran_us, waited) = match t_us {
            // Silence from the later of the last sample and the frame.
            1_000_000 => (1_050_000, false),
            1_100_000..=1_400_000 => (t_us, false),
            _ => (t_us, true),
        };
        assert_eq!(run.ran, at_us(ran_us), "{run:?}");
        assert_eq!(run.waited_for_imu, waited, "{run:?}");
    }
    let silences: Vec<_> = outcome
        .reports
        .iter()
        .filter_map(|(at, report)| report.imu_silence.map(|s| (*at, s)))
        .collect();
    assert_eq!(
        silences,
        [
            (at_us(1_050_000), ImuSilence::Began),
            (at_us(1_500_000), ImuSilence::Ended)
        ]
    );
}

#[test]
fn an_imu_that_never_sends_holds_only_the_first_frame_for_the_hold_limit() {
    let (_, arrivals) = steady(5, &[]);
    let outcome = simulate(
        settings(WaitStrategy::Event, 1024),
        &arrivals,
        at_us(1_000_000),
    );
    let ran: Vec<_> = outcome.runs.iter().map(|run| run.ran).collect();
    assert_eq!(
        ran,
        [300_000, 300_000, 300_000, 300_000, 400_000].map(at_us),
        "the frames that arrived while the first was held run with it"
    );
    assert!(outcome.runs.iter().all(|run| !run.waited_for_imu));
}

#[test]
fn a_silent_radar_misses_its_deadline_once_per_silence() {
    // Frames at 0–0.4 s, none until 1.5 s, then 1.5–1.9 s.
    let frames: Vec<u64> = frame_times(0, 5)
        .into_iter()
        .chain(frame_times(1_500_000, 5))
        .collect();
    let imu_us = imu_times(0, 2_500_000);
    let arrivals = merged(
        stream(Input::Imu, &imu_us, &[0]),
        stream(Input::Frame, &frames, &[0]),
    );
    let outcome = simulate(
        settings(WaitStrategy::TimeTriggered, 1024),
        &arrivals,
        at_us(2_500_000),
    );
    let missed: Vec<_> = outcome
        .reports
        .iter()
        .filter(|(_, report)| report.radar_deadline_missed)
        .map(|(at, _)| at.saturating_duration_since(START))
        .collect();
    assert_eq!(outcome.deadline_misses, 2);
    // 1.5 periods after the last frame, woken by the IMU every 5 ms.
    let expected = [550_000, 2_050_000].map(Duration::from_micros);
    for (missed, expected) in missed.iter().zip(expected) {
        assert!(
            *missed >= expected && *missed <= expected + Duration::from_millis(5),
            "{missed:?}"
        );
    }
    assert_eq!(missed.len(), 2);
}

#[test]
fn a_full_queue_hands_its_oldest_sample_over_early_and_counts_it() {
    // A radar 1 s late: 200 samples arrive before the first frame.
    let imu_us = imu_times(0, 1_000_000);
    let arrivals = merged(
        stream(Input::Imu, &imu_us, &[0]),
        stream(Input::Frame, &[0], &[1_000_000]),
    );
    let outcome = simulate(
        settings(WaitStrategy::Event, 16),
        &arrivals,
        at_us(1_500_000),
    );
    assert_eq!(outcome.fed_early, 200 - 16);
    assert!(outcome.fed_t_s.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(outcome.runs.len(), 1);
}

/// A schedule that has just run a frame published by its reader at
/// `published`, checked at `now`.
fn after_one_frame(strategy: WaitStrategy, published: MonoTime, now: MonoTime) -> Schedule<()> {
    let mut schedule = Schedule::new(settings(strategy, 16), START);
    let mut chain = Recorder::default();
    schedule.on_imu_sample(queued(0), now, &mut chain);
    schedule.on_frame((), 0.0, now);
    let ready = schedule
        .next_frame(now, &mut chain)
        .expect("its IMU is there");
    assert!(ready.waited_for_imu);
    schedule.on_reader_published(published);
    schedule.end_turn(now);
    schedule
}

#[test]
fn time_triggered_blocks_until_shortly_before_the_next_frame_then_polls_for_it() {
    let published = at_us(0);
    let now = at_us(1_000);
    let plan = after_one_frame(WaitStrategy::TimeTriggered, published, now).plan_wait(now);
    assert_eq!(
        plan,
        WaitPlan {
            block_for: Duration::from_micros(98_500),
            poll: Some(PollWindow {
                from: at_us(99_500),
                until: at_us(100_200),
            }),
        }
    );
    // Inside the window: no block, poll at once.
    let now = at_us(99_800);
    let plan = after_one_frame(WaitStrategy::TimeTriggered, published, now).plan_wait(now);
    assert_eq!(plan.block_for, Duration::ZERO);
    assert!(plan.poll.is_some());
    // A frame later than the window: blocked for, as with `event`.
    let now = at_us(100_300);
    let plan = after_one_frame(WaitStrategy::TimeTriggered, published, now).plan_wait(now);
    assert_eq!(plan.poll, None);
    assert_eq!(plan.block_for, POLL_INTERVAL);
}

#[test]
fn event_blocks_until_the_radar_deadline_or_the_poll_interval() {
    let now = at_us(1_000);
    let plan = after_one_frame(WaitStrategy::Event, at_us(0), now).plan_wait(now);
    assert_eq!(
        plan,
        WaitPlan {
            block_for: POLL_INTERVAL,
            poll: None,
        }
    );
    // 60 ms after the last frame, the deadline (150 ms) is 90 ms away.
    let later = now + Duration::from_millis(60);
    let plan = after_one_frame(WaitStrategy::Event, at_us(0), now).plan_wait(later);
    assert_eq!(plan.block_for, Duration::from_millis(90));
}

#[test]
fn a_frame_waiting_for_its_imu_is_woken_when_its_timeout_ends() {
    let mut schedule = Schedule::<()>::new(settings(WaitStrategy::TimeTriggered, 16), START);
    let mut chain = Recorder::default();
    let now = at_us(10_000);
    schedule.on_imu_sample(queued(5_000), now, &mut chain);
    schedule.on_frame((), seconds(20_000), now);
    assert!(schedule.next_frame(now, &mut chain).is_none());
    // No poll window while a frame is held; woken at the IMU's timeout.
    let plan = schedule.plan_wait(now + Duration::from_millis(20));
    assert_eq!(
        plan,
        WaitPlan {
            block_for: Duration::from_millis(30),
            poll: None,
        }
    );
    let ready = schedule
        .next_frame(now + TIMEOUT, &mut chain)
        .expect("the timeout has passed");
    assert!(!ready.waited_for_imu);
    assert_eq!(chain.t_s, [seconds(5_000)]);
    assert_eq!(
        schedule.end_turn(now + TIMEOUT).imu_silence,
        Some(ImuSilence::Began)
    );
}
