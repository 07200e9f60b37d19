//! `osm-alc terrain`: train, apply, evaluate and benchmark the terrain point classifier
//! (arguments and calls in `mission_engine::terrain::cli`).

use super::Output;
pub use mission_engine::terrain::cli::Args;

/// Run `osm-alc terrain`.
pub fn run(args: Args, out: Output) -> anyhow::Result<()> {
    let bar = indicatif::ProgressBar::hidden();
    let on_tree = |done: usize, total: usize| {
        if bar.is_hidden() && !out.json {
            bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
            bar.set_length(total as u64);
            bar.set_style(
                indicatif::ProgressStyle::with_template(
                    "training {bar:40} {pos}/{len} trees ({elapsed})",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        bar.set_position(done as u64);
    };
    let r = mission_engine::terrain::cli::run(
        args,
        mission_engine::bench::Output { json: out.json },
        &on_tree,
    )?;
    bar.finish_and_clear();
    super::bench::print(r, out)
}
