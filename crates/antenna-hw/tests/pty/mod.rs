//! A pseudo-terminal pair for the serial tests: the master is the fake board's end, the
//! slave's path the driver's port.
#![allow(dead_code)]

use std::ffi::CStr;
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::time::Duration;

/// The master (raw, non-blocking) and the slave's path; the slave stays open for the test.
pub fn pty() -> (OwnedFd, String) {
    let (master, slave, path) = pty_pair();
    // Open for the rest of the test: the line stays up whoever else opens or closes it.
    std::mem::forget(slave);
    (master, path)
}

/// The master and the slave (both raw and non-blocking) and the slave's path.
pub fn pty_pair() -> (OwnedFd, OwnedFd, String) {
    let (mut master, mut slave) = (0, 0);
    let mut name = [0 as libc::c_char; 128];
    // SAFETY: openpty writes the two descriptors and the slave's name into valid buffers.
    let r = unsafe {
        libc::openpty(
            &mut master,
            &mut slave,
            name.as_mut_ptr(),
            std::ptr::null(),
            std::ptr::null(),
        )
    };
    assert_eq!(r, 0, "openpty: {}", std::io::Error::last_os_error());
    // SAFETY: both were just opened and are owned here alone.
    let (master, slave) = unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
    // SAFETY: plain termios and fcntl calls on valid descriptors.
    unsafe {
        for fd in [master.as_raw_fd(), slave.as_raw_fd()] {
            let mut t: libc::termios = std::mem::zeroed();
            libc::tcgetattr(fd, &mut t);
            libc::cfmakeraw(&mut t);
            libc::tcsetattr(fd, libc::TCSANOW, &t);
            libc::fcntl(fd, libc::F_SETFL, libc::O_NONBLOCK);
        }
    }
    // SAFETY: name is NUL-terminated by openpty.
    let path = unsafe { CStr::from_ptr(name.as_ptr()) }
        .to_string_lossy()
        .into_owned();
    (master, slave, path)
}

/// Write all of `bytes`, waiting while the pty's buffer is full.
pub fn write_all(fd: i32, mut bytes: &[u8]) {
    while !bytes.is_empty() {
        // SAFETY: bytes is a valid buffer.
        let n = unsafe { libc::write(fd, bytes.as_ptr().cast(), bytes.len()) };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            assert_eq!(e.kind(), std::io::ErrorKind::WouldBlock, "{e}");
            std::thread::sleep(Duration::from_micros(200));
            continue;
        }
        bytes = &bytes[n as usize..];
    }
}
