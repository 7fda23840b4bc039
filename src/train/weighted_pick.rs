//! Drawing one of several datasets in proportion to its frames, so that every training frame
//! is as likely as any other whichever dataset holds it.
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// An index into `weights`, each drawn with probability weight / total (one draw from `rng`).
pub fn pick_by_weight(weights: &[usize], rng: &mut ChaCha8Rng) -> usize {
    let mut pick = rng.random_range(0..weights.iter().sum::<usize>());
    weights
        .iter()
        .position(|&w| {
            let here = pick < w;
            pick = pick.saturating_sub(w);
            here
        })
        .expect("the draw is below the total")
}
