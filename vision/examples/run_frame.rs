//! Developer tool: runs the whole pipeline on `vision::bench_frame()` a few
//! times, for profilers that count instructions (`valgrind --tool=callgrind`)
//! when wall-clock timing is too noisy. `cargo run -p vision --release
//! --example run_frame -- [REPS] [fht|accumulator]`.

fn main() {
    let mut args = std::env::args().skip(1);
    let reps: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let mut params = vision::EstimatorParams::default();
    if args.next().as_deref() == Some("accumulator") {
        params.hough.method = vision::HoughMethod::Accumulator;
    }
    let img = vision::bench_frame();
    let mut cells = 0;
    for _ in 0..reps {
        cells += vision::estimate(&img, &params).cells.len();
    }
    println!("{cells} cell estimates over {reps} runs");
}
