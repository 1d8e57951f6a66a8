//! A request–reply channel between the host and one plugin child process
//! over shared memory: one buffer, a turn word saying whose it is, and a
//! futex to sleep on it. Each side spins a little after handing the turn
//! over, then yields its core for a while (so a step message and the host
//! calls in it cost microseconds, even when the two sides share a core),
//! then sleeps on the futex (so an idle side costs no CPU).

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

/// Bytes for one message or reply (a 640×480 depth image fits).
pub const CAPACITY: usize = 8 << 20;

/// The host's turn: the child has written.
const HOST: u32 = 0;
/// The child's turn: the host has written.
const CHILD: u32 = 1;

/// How long a side waits (spinning, then yielding) after handing the turn
/// over before it sleeps.
const SPIN: Duration = Duration::from_micros(100);

/// The spins before yielding adapt between these (a spin is tens of
/// nanoseconds).
const MIN_SPINS: u32 = 16;
/// See [`MIN_SPINS`].
const MAX_SPINS: u32 = 8192;

/// The shared region's head; the buffer follows it.
#[repr(C)]
struct Head {
    /// Whose turn it is: [`HOST`] or [`CHILD`].
    turn: AtomicU32,
    /// Set while a side sleeps on `turn` (the other then wakes it).
    sleepers: AtomicU32,
    /// Bytes of the message in the buffer.
    len: AtomicU32,
}

/// Room for the head, keeping the buffer aligned.
const HEAD: usize = 64;

/// One side of the channel.
pub struct Channel {
    base: *mut u8,
    /// The turn this side waits for.
    mine: u32,
    fd: i32,
    /// Spins before yielding, adapted to how quickly answers come.
    spins: std::cell::Cell<u32>,
}

// SAFETY: the mapping is only touched through `&mut self` and atomics.
unsafe impl Send for Channel {}

impl Channel {
    /// Creates the shared memory (an anonymous memfd the child inherits)
    /// and maps it: the host's side.
    pub fn create() -> std::io::Result<Self> {
        // SAFETY: plain syscalls; the name is a NUL-terminated literal.
        let fd = unsafe { libc::memfd_create(c"gantry-plugin".as_ptr(), 0) };
        if fd < 0 {
            return Err(std::io::Error::last_os_error());
        }
        // SAFETY: fd is ours.
        if unsafe { libc::ftruncate(fd, (HEAD + CAPACITY) as libc::off_t) } != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Self::map(fd, HOST)
    }

    /// Maps the memory the host created, inherited as `fd`: the child's
    /// side.
    pub fn open(fd: i32) -> std::io::Result<Self> {
        Self::map(fd, CHILD)
    }

    fn map(fd: i32, mine: u32) -> std::io::Result<Self> {
        // SAFETY: a fresh shared mapping of the whole region.
        let base = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                HEAD + CAPACITY,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                fd,
                0,
            )
        };
        if base == libc::MAP_FAILED {
            return Err(std::io::Error::last_os_error());
        }
        Ok(Channel {
            base: base.cast(),
            mine,
            fd,
            spins: std::cell::Cell::new(MAX_SPINS / 4),
        })
    }

    /// The descriptor the child inherits.
    pub fn fd(&self) -> i32 {
        self.fd
    }

    fn head(&self) -> &Head {
        // SAFETY: the region starts with a zero-initialised Head (memfd
        // pages are zero), only accessed through its atomics.
        unsafe { &*self.base.cast::<Head>() }
    }

    /// The buffer, to write a message into before [`Channel::send`].
    pub fn buffer(&mut self) -> &mut [u8] {
        // SAFETY: within the mapping; only the side whose turn it is
        // touches the buffer.
        unsafe { std::slice::from_raw_parts_mut(self.base.add(HEAD), CAPACITY) }
    }

    /// The message received, after [`Channel::wait`].
    pub fn received(&self) -> &[u8] {
        let len = (self.head().len.load(Ordering::Acquire) as usize).min(CAPACITY);
        // SAFETY: within the mapping, written by the other side before it
        // handed the turn over.
        unsafe { std::slice::from_raw_parts(self.base.add(HEAD), len) }
    }

    /// Hands the first `len` bytes of the buffer to the other side.
    pub fn send(&mut self, len: usize) {
        let head = self.head();
        head.len.store(len as u32, Ordering::Relaxed);
        let theirs = 1 - self.mine;
        head.turn.store(theirs, Ordering::Release);
        if head.sleepers.load(Ordering::SeqCst) != 0 {
            futex_wake(&head.turn);
        }
    }

    /// Waits for the other side's message: spins briefly, then sleeps,
    /// calling `check` every `every` while asleep; returns `Err` with what
    /// `check` said when it says to stop waiting.
    pub fn wait<E>(
        &self,
        every: Duration,
        mut check: impl FnMut() -> Result<(), E>,
    ) -> Result<(), E> {
        let head = self.head();
        let started = Instant::now();
        let limit = self.spins.get();
        let (mut spins, mut waited) = (0u32, false);
        while head.turn.load(Ordering::Acquire) != self.mine {
            // Spin while answers come quickly; then yield the core, so the
            // other side runs when the two share one (a busy machine);
            // past `SPIN`, sleep.
            if spins < limit {
                spins += 1;
                std::hint::spin_loop();
                continue;
            }
            waited = true;
            if started.elapsed() < SPIN {
                std::thread::yield_now();
                continue;
            }
            head.sleepers.fetch_add(1, Ordering::SeqCst);
            let theirs = 1 - self.mine;
            if head.turn.load(Ordering::SeqCst) == theirs {
                futex_wait(&head.turn, theirs, every);
            }
            head.sleepers.fetch_sub(1, Ordering::SeqCst);
            if head.turn.load(Ordering::Acquire) != self.mine {
                check()?;
            }
        }
        // Spin longer after an answer that came while spinning, shorter
        // after one that did not.
        self.spins.set(if waited {
            (limit / 2).max(MIN_SPINS)
        } else {
            (limit * 2).min(MAX_SPINS)
        });
        Ok(())
    }
}

impl Drop for Channel {
    fn drop(&mut self) {
        // SAFETY: unmapping our own mapping; the fd is ours.
        unsafe {
            libc::munmap(self.base.cast(), HEAD + CAPACITY);
            libc::close(self.fd);
        }
    }
}

/// Sleeps while `word` holds `value`, at most `timeout`.
fn futex_wait(word: &AtomicU32, value: u32, timeout: Duration) {
    let spec = libc::timespec {
        tv_sec: timeout.as_secs() as libc::time_t,
        tv_nsec: libc::c_long::from(timeout.subsec_nanos() as i32),
    };
    // SAFETY: a futex wait on a word in shared memory (not FUTEX_PRIVATE:
    // the other process wakes it).
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT,
            value,
            &spec as *const libc::timespec,
        );
    }
}

/// Wakes the side sleeping on `word`.
fn futex_wake(word: &AtomicU32) {
    // SAFETY: as above.
    unsafe {
        libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, 1);
    }
}
