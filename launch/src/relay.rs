//! A loopback TCP relay that can stall or be cut (the conformance suite's frozen peer, the
//! fault proxy's stall and disconnect): it forwards every connection it accepts to one
//! target, byte for byte, until it is told to stall. From then on it forwards nothing in
//! either direction and holds every connection (and accepts new ones) without answering,
//! which is what a frozen process looks like from the other end: the kernel still holds
//! the sockets, nothing comes back, and Zenoh's lease is the only way to notice.
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread;
use std::time::Duration;

/// A running relay (threads end when it is dropped and its connections close).
pub struct Relay {
    /// The loopback port it listens on.
    pub port: u16,
    stalled: Arc<AtomicBool>,
    closed: Arc<AtomicBool>,
}

impl Relay {
    /// Listen on a fresh loopback port and forward to `target`.
    pub fn start(target: SocketAddr) -> std::io::Result<Relay> {
        Relay::start_on(([127, 0, 0, 1], 0).into(), target)
    }

    /// Listen on `listen` (port 0: a fresh one) and forward to `target`.
    pub fn start_on(listen: SocketAddr, target: SocketAddr) -> std::io::Result<Relay> {
        let listener = TcpListener::bind(listen)?;
        let port = listener.local_addr()?.port();
        let stalled = Arc::new(AtomicBool::new(false));
        let closed = Arc::new(AtomicBool::new(false));
        let (s, c) = (stalled.clone(), closed.clone());
        thread::spawn(move || {
            for conn in listener.incoming() {
                if c.load(Ordering::SeqCst) {
                    break;
                }
                let Ok(inbound) = conn else { continue };
                if s.load(Ordering::SeqCst) {
                    // A frozen process's listen backlog: accepted by the kernel, never served.
                    hold(inbound, c.clone());
                    continue;
                }
                let Ok(outbound) = TcpStream::connect(target) else {
                    continue;
                };
                for (from, to) in [(&inbound, &outbound), (&outbound, &inbound)] {
                    if let (Ok(a), Ok(b)) = (from.try_clone(), to.try_clone()) {
                        let (s, c) = (s.clone(), c.clone());
                        thread::spawn(move || pump(a, b, s, c));
                    }
                }
            }
        });
        Ok(Relay {
            port,
            stalled,
            closed,
        })
    }

    /// Stop forwarding (for good).
    pub fn stall(&self) {
        self.stalled.store(true, Ordering::SeqCst);
    }

    /// Close every connection and stop listening: what a cut cable or a dead host's reset
    /// looks like from both ends (within the pumps' 50 ms poll).
    pub fn cut(&self) {
        if !self.closed.swap(true, Ordering::SeqCst) {
            // Wake the accept loop so it sees the flag.
            let _ = TcpStream::connect(("127.0.0.1", self.port));
        }
    }
}

impl Drop for Relay {
    fn drop(&mut self) {
        self.cut();
    }
}

/// Keep a connection open without reading it until the relay closes.
fn hold(conn: TcpStream, closed: Arc<AtomicBool>) {
    thread::spawn(move || {
        while !closed.load(Ordering::SeqCst) {
            thread::sleep(Duration::from_millis(50));
        }
        let _ = conn.shutdown(Shutdown::Both);
    });
}

/// Copy `from` to `to` until either closes; once stalled, read nothing more (the bytes
/// stay in the kernel's buffers) until the relay closes.
fn pump(mut from: TcpStream, mut to: TcpStream, stalled: Arc<AtomicBool>, closed: Arc<AtomicBool>) {
    let _ = from.set_read_timeout(Some(Duration::from_millis(50)));
    let mut buf = vec![0u8; 64 * 1024];
    loop {
        if closed.load(Ordering::SeqCst) {
            break;
        }
        if stalled.load(Ordering::SeqCst) {
            thread::sleep(Duration::from_millis(50));
            continue;
        }
        match from.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => {
                if stalled.load(Ordering::SeqCst) {
                    // Read just as the stall began: drop it, as a frozen peer would never
                    // have sent it.
                    continue;
                }
                if to.write_all(&buf[..n]).is_err() {
                    break;
                }
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => break,
        }
    }
    let _ = to.shutdown(Shutdown::Both);
    let _ = from.shutdown(Shutdown::Both);
}

/// A loopback port nobody listens on, below Linux's ephemeral range (a port handed out for
/// `:0` may come back an instant later as the local port of a connecting socket).
pub fn free_port() -> Result<u16, String> {
    let seed: [u8; 2] = plunge_proto::auth::random_bytes()?;
    let start = u16::from_le_bytes(seed) % 12000;
    for k in 0..12000u16 {
        let port = 20000 + (start + k) % 12000;
        if TcpListener::bind(("127.0.0.1", port)).is_ok() {
            return Ok(port);
        }
    }
    Err("no free loopback port in 20000-31999".into())
}

/// The socket address of a Zenoh locator `tcp/HOST:PORT`; `what` names it in the error.
pub fn tcp_addr(what: &str, locator: &str) -> Result<SocketAddr, String> {
    use std::net::ToSocketAddrs;
    let addr = locator
        .strip_prefix("tcp/")
        .ok_or_else(|| format!("{what} {locator:?}: need tcp/HOST:PORT"))?;
    addr.to_socket_addrs()
        .map_err(|e| format!("{what} {locator:?}: {e}"))?
        .next()
        .ok_or_else(|| format!("{what} {locator:?}: no address"))
}
