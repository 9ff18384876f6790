//! The events of a log, derived from one state to the next as the states are written.
//!
//! A "contact" event means that the exploration task acted on a detected contact, at the tick
//! it took as the detection (the tick a tap reports as its `detection_tick`):
//! - a press tap: the task enters the press on the tick its watched detector fires;
//! - a touch tap: the task counts the tap, detected by the dynamic observer, on that tick.
//!
//! A detection the task acted on is what it took for a contact: a false one is logged as one
//! too, and its press ends as a lost tap (x_c NaN).
//!
//! The four detectors also latch on a beam that rings in free space, and fire beside the
//! watched one or while the task is not approaching (touch taps watch none of them). A latch
//! from all armed, on a state without a contact event, is a "detector_latched" event
//! ("detectors fired, not acted on"): a false alarm is worth seeing in a log, but no contact.

use serde_json::{Value, json};

use crate::protocol::state::AntennaState;
use antenna_core::exploration::Phase;

/// One event: its kind, its words, its numbers.
pub type Event = (&'static str, String, Value);

/// The detectors' names in the order of the state's bits (the configuration's names).
const DETECTOR_NAMES: [&str; 4] = ["r", "dr", "s", "ds"];

/// The phase's code as the state carries it (0 is "no task").
fn phase_code(phase: Phase) -> u32 {
    phase.code() as u32 + 1
}

fn phase_name(code: u32) -> &'static str {
    match code {
        0 => "none",
        c => Phase::ALL
            .get(c as usize - 1)
            .map_or("unknown", |p| p.name()),
    }
}

/// The detectors of a bit set, by name ("s+ds"; "none" for no bit).
fn detector_names(bits: u32) -> String {
    let names: Vec<&str> = DETECTOR_NAMES
        .iter()
        .enumerate()
        .filter(|(i, _)| bits & (1 << i) != 0)
        .map(|(_, n)| *n)
        .collect();
    if names.is_empty() {
        "none".into()
    } else {
        names.join("+")
    }
}

/// The contacts the task acted on that `s` is the first state to show: one, or none; two
/// when lost samples hid a tap and the next detection.
fn contact_events(previous: Option<&AntennaState>, s: &AntennaState) -> Vec<Event> {
    let mut events = Vec::new();
    let Some(p) = previous else {
        return events;
    };
    // A touch tap is counted on its detection's tick; a press tap's count comes seconds after
    // its detection, unless the press was lost with the samples before this one.
    if s.taps[0] > p.taps[0] && s.contact_tick[0] > p.tick[0] {
        let detection = s.contact_tick[0];
        // Only a touch tap detects and taps on one tick; a press tap seen whole within lost
        // samples cannot be told from one, nor can the detectors at its detection be read.
        let (by, fired, latched, words) = if detection == s.tick[0] {
            (
                json!("observer"),
                json!(s.detector_fired[0]),
                json!(s.detector_latched[0]),
                format!(
                    "contact detected by the observer (detectors latched: {})",
                    detector_names(s.detector_latched[0])
                ),
            )
        } else {
            (
                Value::Null,
                Value::Null,
                Value::Null,
                format!("contact detected at tick {detection} (samples lost)"),
            )
        };
        events.push((
            "contact",
            words,
            json!({
                "detection_tick": detection,
                "by": by,
                "detectors_fired": fired,
                "detectors_latched": latched,
            }),
        ));
    }
    let press = phase_code(Phase::Press);
    if s.task_phase[0] == press && p.task_phase[0] != press {
        if s.sequence[0] == p.sequence[0] + 1 {
            events.push((
                "contact",
                format!(
                    "contact detected by {} (latched: {})",
                    detector_names(s.detector_fired[0]),
                    detector_names(s.detector_latched[0])
                ),
                json!({
                    "detection_tick": s.tick[0],
                    "by": "detectors",
                    "detectors_fired": s.detector_fired[0],
                    "detectors_latched": s.detector_latched[0],
                }),
            ));
        } else {
            // The press began in ticks whose samples were lost: its tap will tell the tick.
            events.push((
                "contact",
                format!(
                    "contact detected between ticks {} and {} (samples lost)",
                    p.tick[0], s.tick[0]
                ),
                json!({
                    "detection_tick": Value::Null,
                    "by": "detectors",
                    "detectors_fired": Value::Null,
                    "detectors_latched": Value::Null,
                }),
            ));
        }
    }
    events
}

/// The events from one state to the next.
pub fn events_between(previous: Option<&AntennaState>, s: &AntennaState) -> Vec<Event> {
    let mut events = Vec::new();
    let p = previous.copied().unwrap_or_default();
    if let Some(prev) = previous {
        let missing = s.sequence[0].saturating_sub(prev.sequence[0] + 1);
        if missing > 0 {
            events.push((
                "lost_samples",
                format!("{missing} samples lost before this one"),
                json!({"missing": missing, "after_sequence": prev.sequence[0]}),
            ));
        }
    }
    if s.task_phase != p.task_phase || previous.is_none() && s.task_phase[0] != 0 {
        events.push((
            "phase",
            format!(
                "task: {} -> {}",
                phase_name(p.task_phase[0]),
                phase_name(s.task_phase[0])
            ),
            json!({"from": p.task_phase[0], "to": s.task_phase[0]}),
        ));
    }
    let contacts = contact_events(previous, s);
    let acted_on = !contacts.is_empty();
    events.extend(contacts);
    if !acted_on && s.detector_latched[0] != 0 && p.detector_latched[0] == 0 {
        events.push((
            "detector_latched",
            format!(
                "detectors fired, not acted on: {}",
                detector_names(s.detector_latched[0])
            ),
            json!({
                "detectors_latched": s.detector_latched[0],
                "detectors_fired": s.detector_fired[0],
            }),
        ));
    }
    if s.taps[0] > p.taps[0] {
        events.push((
            "tap",
            format!(
                "tap {}: x_c {:.3} m at [{:.4}, {:.4}, {:.4}] m",
                s.taps[0],
                s.contact_arc_length_m[0],
                s.contact_point_m[0],
                s.contact_point_m[1],
                s.contact_point_m[2]
            ),
            json!({
                "taps": s.taps[0],
                "arc_length_m": finite_or_null(s.contact_arc_length_m[0]),
                "point_m": s.contact_point_m.map(finite_or_null),
                "detection_tick": s.contact_tick[0],
            }),
        ));
    }
    if s.command_kind[0] != 0 {
        events.push((
            "command",
            format!(
                "command {} (kind {}): {}",
                s.command_id[0],
                s.command_kind[0],
                if s.command_refusal[0] == 0 {
                    "accepted".to_string()
                } else {
                    format!("refused (code {})", s.command_refusal[0])
                }
            ),
            json!({
                "id": s.command_id[0],
                "kind": s.command_kind[0],
                "refusal": s.command_refusal[0],
                "mode": s.command_mode[0],
                "target_rad": s.command_target_rad.map(finite_or_null),
                "duration_s": finite_or_null(s.command_duration_s[0]),
            }),
        ));
    }
    if s.safety_fault[0] != 0 && p.safety_fault[0] != s.safety_fault[0] {
        events.push((
            "fault",
            format!("safety fault (code {})", s.safety_fault[0]),
            json!({"code": s.safety_fault[0]}),
        ));
    }
    let cut = crate::protocol::state::fault_bits::CUT;
    if s.fault_flags[0] & cut != 0 && p.fault_flags[0] & cut == 0 {
        events.push(("cut", "motors cut".into(), json!({})));
    }
    events
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The state of `tick` in the task's `phase`, its sequence the tick's.
    fn state(tick: u64, phase: Phase) -> AntennaState {
        AntennaState {
            tick: [tick],
            sequence: [tick],
            sequence_check: [tick],
            task_phase: [phase_code(phase)],
            ..Default::default()
        }
    }

    fn tapped(mut s: AntennaState, taps: u32, detection_tick: u64) -> AntennaState {
        s.taps = [taps];
        s.contact_tick = [detection_tick];
        s
    }

    fn kinds(events: &[Event]) -> Vec<&str> {
        events.iter().map(|e| e.0).collect()
    }

    #[test]
    fn a_latch_in_the_approach_is_no_contact_and_the_press_that_follows_is_one() {
        let approach = state(10, Phase::Approach);
        let mut latched = state(11, Phase::Approach);
        latched.detector_fired = [0b0100];
        latched.detector_latched = [0b0100];
        let events = events_between(Some(&approach), &latched);
        assert_eq!(kinds(&events), ["detector_latched"]);
        assert_eq!(events[0].1, "detectors fired, not acted on: s");
        let mut press = state(12, Phase::Press);
        press.detector_fired = [0b1000];
        press.detector_latched = [0b1100];
        let events = events_between(Some(&latched), &press);
        assert_eq!(kinds(&events), ["phase", "contact"]);
        assert_eq!(events[1].1, "contact detected by ds (latched: s+ds)");
        assert_eq!(events[1].2["detection_tick"], 12);
        assert_eq!(events[1].2["by"], "detectors");
        // The tap, seconds later, names that detection and is no second contact.
        let hold = state(4000, Phase::Hold);
        let release = tapped(state(4001, Phase::Release), 1, 12);
        assert_eq!(
            kinds(&events_between(Some(&hold), &release)),
            ["phase", "tap"]
        );
    }

    #[test]
    fn a_touch_tap_is_a_contact_detected_by_the_observer_on_the_tap_s_tick() {
        let approach = state(10, Phase::Approach);
        let mut retract = tapped(state(11, Phase::Retract), 1, 11);
        retract.detector_latched = [0b0010];
        let events = events_between(Some(&approach), &retract);
        assert_eq!(kinds(&events), ["phase", "contact", "tap"]);
        assert_eq!(events[1].2["detection_tick"], 11);
        assert_eq!(events[1].2["by"], "observer");
    }

    #[test]
    fn a_press_begun_in_lost_samples_is_one_contact_whose_tick_is_unknown() {
        let approach = state(10, Phase::Approach);
        let press = state(15, Phase::Press);
        let events = events_between(Some(&approach), &press);
        assert_eq!(kinds(&events), ["lost_samples", "phase", "contact"]);
        assert!(events[2].2["detection_tick"].is_null());
        assert_eq!(
            events[2].1,
            "contact detected between ticks 10 and 15 (samples lost)"
        );
        let hold = state(4000, Phase::Hold);
        let release = tapped(state(4001, Phase::Release), 1, 12);
        assert_eq!(
            kinds(&events_between(Some(&hold), &release)),
            ["phase", "tap"]
        );
    }

    #[test]
    fn a_whole_press_in_lost_samples_is_one_contact_at_its_tap_s_detection() {
        let approach = state(10, Phase::Approach);
        let release = tapped(state(5000, Phase::Release), 1, 12);
        let events = events_between(Some(&approach), &release);
        assert_eq!(kinds(&events), ["lost_samples", "phase", "contact", "tap"]);
        assert_eq!(events[2].2["detection_tick"], 12);
        assert!(events[2].2["by"].is_null());
    }

    #[test]
    fn lost_samples_hiding_a_tap_and_the_next_press_are_two_contacts() {
        let approach = state(4000, Phase::Approach);
        let press = tapped(state(9000, Phase::Press), 1, 4005);
        let events = events_between(Some(&approach), &press);
        assert_eq!(
            kinds(&events),
            ["lost_samples", "phase", "contact", "contact", "tap"]
        );
        assert_eq!(events[2].2["detection_tick"], 4005);
        assert!(events[3].2["detection_tick"].is_null());
    }

    #[test]
    fn the_first_state_of_a_log_shows_no_contact() {
        let press = tapped(state(12, Phase::Press), 1, 12);
        assert!(!kinds(&events_between(None, &press)).contains(&"contact"));
    }
}
