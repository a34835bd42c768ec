//! A node's start: stop signals handled from its first line, and a connection to the ROS
//! master made once the master answers.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

/// Set when SIGINT, SIGTERM or SIGHUP arrives, whenever it arrives.
static STOP: AtomicBool = AtomicBool::new(false);

/// Makes SIGINT, SIGTERM and SIGHUP mark the node stopped ([`stopped`]) and, once connected,
/// shut it down. Called first thing in a node's `main`, before the OpenMP re-exec too: the
/// exec resets a handled signal to its default action, so a signal before the new image
/// installs its own ends the process instead of being lost. (A node that a shell starts in the
/// background inherits SIGINT ignored; rosrust's own handler, installed only once connected,
/// left a SIGINT of the first seconds unseen, and the node ran on until it was killed.)
pub fn handle_stop_signals(program: &str) {
    if let Err(e) = ctrlc::set_handler(|| {
        STOP.store(true, Ordering::SeqCst);
        if rosrust::is_initialized() {
            rosrust::shutdown();
        }
    }) {
        eprintln!("{program}: cannot handle SIGINT / SIGTERM: {e}");
    }
}

/// Connects to the ROS master as `name`, retrying while there is none. A stop signal that
/// arrives while it connects shuts the new connection down at once, so the node's spin returns
/// (`false`: the signal came before any connection; nothing has started).
pub fn connect(name: &str) -> bool {
    let uri = rosrust::master_uri();
    let mut said = false;
    while !STOP.load(Ordering::SeqCst) {
        // each failed `try_init` leaves an XML-RPC server and its threads behind: try it only
        // once the master's port answers
        let result = if master_answers(&uri) {
            rosrust::try_init_with_options(name, false).map_err(|e| e.to_string())
        } else {
            Err(format!("nothing answers at {uri}"))
        };
        match result {
            Ok(()) => {
                if STOP.load(Ordering::SeqCst) {
                    rosrust::shutdown();
                }
                return true;
            }
            Err(e) => {
                if !said {
                    eprintln!("{name}: no ROS master yet ({e}); waiting for it");
                    said = true;
                }
                std::thread::sleep(Duration::from_millis(500));
            }
        }
    }
    false
}

/// Whether a stop signal has arrived.
pub fn stopped() -> bool {
    STOP.load(Ordering::SeqCst)
}

/// Whether a TCP connection to the host and port of the master's `uri` (`http://host:port/`)
/// opens within half a second.
fn master_answers(uri: &str) -> bool {
    use std::net::{TcpStream, ToSocketAddrs};
    let rest = uri.split_once("://").map_or(uri, |(_, r)| r);
    let authority = rest.split('/').next().unwrap_or(rest);
    let Ok(addresses) = authority.to_socket_addrs() else {
        return false;
    };
    addresses
        .into_iter()
        .any(|a| TcpStream::connect_timeout(&a, Duration::from_millis(500)).is_ok())
}
