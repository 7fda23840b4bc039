//! The bench's count of posts refused as busy reads the service's own `/metrics` text: only
//! the decoders-busy and queue-full refusals count.
use mcmot::bench::http_load::busy_rejections_in;
use mcmot::serve::metrics::Metrics;

#[test]
fn only_busy_refusals_are_counted_from_the_served_metrics() {
    let metrics = Metrics::new();
    assert_eq!(busy_rejections_in(&metrics.render()), 0);
    let rejected = &metrics.rejected_requests;
    rejected.with_label_values(&["decoders_busy"]).inc_by(3);
    rejected.with_label_values(&["queue_full"]).inc_by(2);
    rejected
        .with_label_values(&["timestep_not_increasing"])
        .inc_by(7);
    assert_eq!(busy_rejections_in(&metrics.render()), 5);
}
