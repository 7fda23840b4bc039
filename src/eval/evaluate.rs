//! Scores one sequence in one tool's semantics. HOTA always comes from TrackEval's definition,
//! as py-motmetrics has none (docs/design.md §10).
use super::distance::Distance;
use super::frame_data::Sequence;
use super::pairwise::pairwise_frames;
use super::scores::{Mode, Scores};
use super::{motmetrics, trackeval, EvalError};

pub fn evaluate<D: Distance>(
    sequence: &Sequence<D::Geometry>,
    distance: &D,
    mode: Mode,
) -> Result<Scores, EvalError> {
    sequence.check_unique_ids()?;
    let frames = pairwise_frames(sequence, distance);
    let (clear, identity) = match mode {
        Mode::Motmetrics => {
            let events = motmetrics::accumulator::accumulate(&frames);
            (
                motmetrics::clear::clear_counts(&events),
                motmetrics::identity::identity_counts(&frames),
            )
        }
        Mode::Trackeval => {
            let threshold = distance.trackeval_threshold();
            (
                trackeval::clear::clear_counts(&frames, threshold),
                trackeval::identity::identity_counts(&frames, threshold),
            )
        }
    };
    Ok(Scores {
        mode,
        clear,
        identity,
        hota: trackeval::hota::hota_counts(&frames),
        combined: false,
    })
}
