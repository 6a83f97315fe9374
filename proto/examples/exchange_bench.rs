//! Cost of one coupling exchange over real Zenoh (TCP loopback, two sessions in one
//! process, the same `Link` the nodes use) against a plain memcpy of the same bytes.
//! One exchange = a frame of the given size out (encoded with its checksum) and one of the
//! same size back, each decoded and checked.
//!
//!     cargo run --release -p plunge-proto --example exchange_bench
use plunge_proto::msg::{FieldFrame, Handshake, Role};
use plunge_proto::transport::{Endpoints, Link, LinkConfig};
use plunge_proto::{decode_frame, encode_frame, make_field};
use std::time::{Duration, Instant};

const SIZES: [usize; 5] = [64 << 10, 256 << 10, 1 << 20, 8 << 20, 32 << 20];

fn frame(values: &[f64], step: u64) -> Vec<u8> {
    encode_frame(FieldFrame {
        run_id: "bench".into(),
        step,
        fields: vec![make_field("payload", values)],
        ..Default::default()
    })
}

fn reps(bytes: usize) -> usize {
    (200 * (1 << 20) / bytes).clamp(10, 300)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    plunge_proto::transport::keep_large_buffers();
    let port = std::net::TcpListener::bind("127.0.0.1:0")?
        .local_addr()?
        .port();
    let ep = format!("tcp/127.0.0.1:{port}");
    let echo_cfg = LinkConfig::new(
        "bench",
        Role::Fluid,
        Role::Dem,
        Endpoints {
            listen: vec![ep.clone()],
            connect: vec![],
        },
    );
    let echo = std::thread::spawn(move || -> Result<(), String> {
        let mut link = Link::open(echo_cfg).map_err(|e| e.to_string())?;
        link.handshake(Handshake::default())
            .map_err(|e| e.to_string())?;
        let total: usize = SIZES.iter().map(|&b| reps(b) + 3).sum();
        for _ in 0..total {
            let bytes = link.recv_frame().map_err(|e| e.to_string())?;
            let f = decode_frame(&bytes, "bench").map_err(|e| e.to_string())?;
            link.send_frame(encode_frame(f))
                .map_err(|e| e.to_string())?;
        }
        link.finish(0, Duration::from_secs(2))
            .map_err(|e| e.to_string())
    });
    let mut link = Link::open(LinkConfig::new(
        "bench",
        Role::Dem,
        Role::Fluid,
        Endpoints {
            listen: vec![],
            connect: vec![ep],
        },
    ))?;
    link.handshake(Handshake::default())?;
    println!("| frame size | memcpy (one way) | codec only (both ways) | Zenoh exchange, median | p90 | exchange / memcpy | MB/s (both ways) |");
    println!("|---|---|---|---|---|---|---|");
    for &bytes in &SIZES {
        let values: Vec<f64> = (0..bytes / 8).map(|i| i as f64).collect();
        let mut dst = vec![0.0f64; values.len()];
        let t = Instant::now();
        let copies = 20;
        for _ in 0..copies {
            dst.copy_from_slice(&values);
            std::hint::black_box(&mut dst);
        }
        let memcpy = t.elapsed().as_secs_f64() / copies as f64;
        // The codec alone: what both sides do to one frame each way, without the transport.
        let t = Instant::now();
        for k in 0..copies {
            let f = decode_frame(&frame(&values, k as u64), "bench")?;
            let back = decode_frame(&encode_frame(f), "bench")?;
            std::hint::black_box(plunge_proto::field_values(&back, "payload")?);
        }
        let codec = t.elapsed().as_secs_f64() / copies as f64;
        let n = reps(bytes);
        let mut times = Vec::with_capacity(n);
        for k in 0..n + 3 {
            let t = Instant::now();
            link.send_frame(frame(&values, k as u64))?;
            let back = link.recv_frame()?;
            let f = decode_frame(&back, "bench")?;
            assert_eq!(f.step, k as u64);
            if k >= 3 {
                times.push(t.elapsed().as_secs_f64());
            }
        }
        times.sort_by(f64::total_cmp);
        let med = times[times.len() / 2];
        let p90 = times[times.len() * 9 / 10];
        let label = if bytes >= 1 << 20 {
            format!("{} MiB", bytes >> 20)
        } else {
            format!("{} KiB", bytes >> 10)
        };
        println!(
            "| {label} | {:.3} ms | {:.3} ms | {:.3} ms | {:.3} ms | {:.0}× | {:.0} |",
            memcpy * 1e3,
            codec * 1e3,
            med * 1e3,
            p90 * 1e3,
            med / memcpy,
            2.0 * bytes as f64 / med / 1e6
        );
    }
    link.finish(0, Duration::from_secs(2))?;
    echo.join().map_err(|_| "echo thread panicked")??;
    Ok(())
}
