//! The sound writer both builds run on their sound thread: chunks of the
//! soundtrack go to a [`Device`] from where the picture starts, and after
//! every write what the device has played is published for the picture
//! clock ([`crate::clock`]). A device that keeps no queue (a file, a null
//! sink) takes sound as fast as it comes, so it is held to real time.
//! What is played, the wall clock and where the measures go are the
//! caller's ([`Feed`]); the device is any backend ([`crate::Pcm`]).

use crate::SoundError;

/// Frames rendered and written at a time.
pub const CHUNK: usize = 1024;
/// The device's buffer asked for, microseconds: short enough that the
/// picture's clock follows closely, long enough not to run dry.
pub const LATENCY_US: u32 = 100_000;

/// A playback device, 16-bit stereo, interleaved.
pub trait Device {
    /// Writes all of `frames`, waiting while the device's buffer is full;
    /// an underrun is recovered from and counted.
    fn write(&mut self, frames: &[[i16; 2]]) -> Result<(), SoundError>;
    /// Frames written but not yet heard (0 when the device cannot say).
    fn delay(&mut self) -> u64;
    /// How many times the device has run dry so far.
    fn underruns(&self) -> u32;
    /// Waits until everything written has been played.
    fn drain(&mut self);
}

/// What the writer is to do next.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    /// Write the first `n` frames of the chunk.
    Frames(usize),
    /// Nothing to write yet: look again in a moment.
    Wait,
    /// The soundtrack is over: play out what is queued.
    End,
    /// Stop now (the user quit).
    Stop,
}

/// The soundtrack and the world around the writer.
pub trait Feed {
    /// Fills the start of `chunk` with the frames from intro frame `at` on.
    fn next(&mut self, at: u64, chunk: &mut [[i16; 2]; CHUNK]) -> Next;
    /// The wall clock, seconds from any origin.
    fn now(&self) -> f64;
    fn sleep(&self, seconds: f64);
    /// The device has played up to intro frame `frame` at wall time `at`.
    fn heard(&mut self, frame: u64, at: f64);
    /// The device's underruns so far, after each write.
    fn underruns(&mut self, _count: u32) {}
}

/// How the writer ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ended {
    /// The soundtrack played out to its end.
    PlayedOut,
    /// Stopped before the end.
    Stopped,
}

/// Seconds the writer waits when the feed has nothing yet.
const WAIT: f64 = 0.001;

/// Writes `feed` to `device` from intro frame `origin` on, at `rate` frames
/// a second, until the feed ends or stops; an error of the device ends it.
pub fn write<D: Device, F: Feed>(device: &mut D, feed: &mut F, origin: u64, rate: u32) -> Result<Ended, SoundError> {
    let mut chunk = [[0i16; 2]; CHUNK];
    let began = feed.now();
    let mut written = 0u64;
    loop {
        let n = match feed.next(origin + written, &mut chunk) {
            Next::Frames(n) => n.min(CHUNK),
            Next::Wait => {
                feed.sleep(WAIT);
                continue;
            }
            Next::Stop => return Ok(Ended::Stopped),
            Next::End => break,
        };
        let wrote = device.write(&chunk[..n]);
        feed.underruns(device.underruns());
        wrote?;
        written += n as u64;
        let delay = device.delay();
        let played = written.saturating_sub(delay);
        let now = feed.now();
        feed.heard(origin + played, now);
        if delay == 0 {
            let ahead = played as f64 / rate as f64 - (now - began);
            if ahead > 0.0 {
                feed.sleep(ahead);
            }
        }
    }
    device.drain();
    let now = feed.now();
    feed.heard(origin + written, now);
    Ok(Ended::PlayedOut)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::vec::Vec;

    /// A device that keeps `queue` frames and records what it was given.
    struct Fake {
        got: Vec<[i16; 2]>,
        queue: u64,
        drained: bool,
        fail_after: Option<usize>,
    }

    impl Device for Fake {
        fn write(&mut self, frames: &[[i16; 2]]) -> Result<(), SoundError> {
            if self.fail_after.is_some_and(|n| self.got.len() >= n) {
                return Err(SoundError::Write(c"gone"));
            }
            self.got.extend_from_slice(frames);
            Ok(())
        }
        fn delay(&mut self) -> u64 {
            self.queue.min(self.got.len() as u64)
        }
        fn underruns(&self) -> u32 {
            0
        }
        fn drain(&mut self) {
            self.drained = true;
        }
    }

    /// Frame `i` of the soundtrack is `[i, -i]`, up to `end`; the clock
    /// moves only when the writer sleeps.
    struct Counting {
        end: u64,
        waits: u32,
        now: core::cell::Cell<f64>,
        heard: Vec<(u64, f64)>,
        stop_at: Option<u64>,
    }

    impl Feed for Counting {
        fn next(&mut self, at: u64, chunk: &mut [[i16; 2]; CHUNK]) -> Next {
            if self.stop_at.is_some_and(|s| at >= s) {
                return Next::Stop;
            }
            if self.waits > 0 {
                self.waits -= 1;
                return Next::Wait;
            }
            if at >= self.end {
                return Next::End;
            }
            let n = (self.end - at).min(700) as usize;
            for (i, f) in chunk[..n].iter_mut().enumerate() {
                let v = (at + i as u64) as i16;
                *f = [v, -v];
            }
            Next::Frames(n)
        }
        fn now(&self) -> f64 {
            self.now.get()
        }
        fn sleep(&self, seconds: f64) {
            self.now.set(self.now.get() + seconds);
        }
        fn heard(&mut self, frame: u64, at: f64) {
            self.heard.push((frame, at));
        }
    }

    fn feed(end: u64) -> Counting {
        Counting { end, waits: 2, now: core::cell::Cell::new(10.0), heard: Vec::new(), stop_at: None }
    }

    #[test]
    fn every_frame_is_written_once_in_order_and_heard_behind_the_queue() {
        let mut device = Fake { got: Vec::new(), queue: 300, drained: false, fail_after: None };
        let mut f = feed(5000);
        assert_eq!(write(&mut device, &mut f, 1000, 48_000), Ok(Ended::PlayedOut));
        let want: Vec<[i16; 2]> = (1000..5000).map(|i| [i as i16, -(i as i16)]).collect();
        assert_eq!(device.got, want);
        assert!(device.drained);
        // After the first write of 700: 400 heard; at the end, all of it.
        assert_eq!(f.heard.first().map(|h| h.0), Some(1400));
        assert_eq!(f.heard.last().map(|h| h.0), Some(5000));
        assert!(f.heard.windows(2).all(|w| w[0].0 <= w[1].0), "heard never goes back");
    }

    #[test]
    fn a_device_without_a_queue_is_held_to_real_time() {
        let mut device = Fake { got: Vec::new(), queue: 0, drained: false, fail_after: None };
        let mut f = feed(48_000);
        write(&mut device, &mut f, 0, 48_000).unwrap();
        // One second of sound takes one second, the two waits for the feed
        // included.
        let elapsed = f.now.get() - 10.0;
        assert!((elapsed - 1.0).abs() < 1e-9, "{elapsed}");
    }

    #[test]
    fn a_stop_ends_without_playing_out_and_an_error_is_returned() {
        let mut device = Fake { got: Vec::new(), queue: 10, drained: false, fail_after: None };
        let mut f = Counting { stop_at: Some(2400), ..feed(5000) };
        assert_eq!(write(&mut device, &mut f, 1000, 48_000), Ok(Ended::Stopped));
        assert!(!device.drained);
        let mut failing = Fake { got: Vec::new(), queue: 10, drained: false, fail_after: Some(1400) };
        assert_eq!(write(&mut failing, &mut feed(5000), 0, 48_000), Err(SoundError::Write(c"gone")));
    }
}
