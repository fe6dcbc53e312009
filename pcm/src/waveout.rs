//! Sound out on Windows through waveOut (winmm), which every Windows since
//! 95 has and Wine maps onto its own audio drivers. The same operations as
//! the ALSA side: open the default device for 16-bit stereo at a rate, write
//! frames (waiting while the device's buffers are full), say how many frames
//! are written but not yet heard (the picture clock follows that, see
//! [`crate::clock`]), count the times the device ran dry, drain.
//!
//! The device plays a ring of [`BUFFERS`] buffers, together about the
//! latency asked; a write fills the buffer in turn and hands it to the
//! device once full. The buffers and their headers live in one block from
//! the process heap, which stays put while the device reads it (the `Pcm`
//! itself may move). The device signals an event each time it finishes a
//! buffer; a write waiting for one sleeps on that event.

use core::mem::size_of;
use core::ptr::{addr_of, addr_of_mut, null, null_mut};
use windows_sys::Win32::Foundation::{CloseHandle, HANDLE};
use windows_sys::Win32::Media::Audio::{
    waveOutClose, waveOutGetPosition, waveOutOpen, waveOutPrepareHeader, waveOutReset, waveOutUnprepareHeader, waveOutWrite, CALLBACK_EVENT,
    HWAVEOUT, WAVEFORMATEX, WAVEHDR, WAVERR_BADFORMAT, WAVE_FORMAT_PCM, WAVE_MAPPER, WHDR_DONE,
};
use windows_sys::Win32::Media::{
    MMSYSERR_ALLOCATED, MMSYSERR_BADDEVICEID, MMSYSERR_NODRIVER, MMSYSERR_NOERROR, MMSYSERR_NOMEM, MMTIME, TIME_BYTES, TIME_SAMPLES,
};
use windows_sys::Win32::System::Memory::{GetProcessHeap, HeapAlloc, HeapFree, HEAP_ZERO_MEMORY};
use windows_sys::Win32::System::Threading::{CreateEventW, WaitForSingleObject};

/// Buffers in the ring: one is filled while the others play.
const BUFFERS: usize = 4;
/// The most frames a buffer holds (0.1 s at 48 kHz).
const MAX_PERIOD: usize = 4800;
/// The fewest, so that a tiny latency still leaves the device some margin.
const MIN_PERIOD: usize = 256;
/// Bytes per frame: two 16-bit samples.
const FRAME_BYTES: u32 = 4;
/// How long a write waits for a buffer on each round (ms) before looking again.
const WAKE_MS: u32 = 50;
/// A device that finishes no buffer for this long has stopped (ms).
const STALL_MS: u32 = 5_000;

/// Why there is no sound.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SoundError {
    /// The default device cannot be opened: winmm's code.
    NoDevice(u32),
    /// The device refuses 16-bit stereo at the rate asked.
    Refused,
    /// Memory for the buffers or their event could not be had.
    NoMemory,
    /// Writing failed (winmm's code), or the device stopped playing (0).
    Write(u32),
}

impl SoundError {
    /// What went wrong, in words, and winmm's reason (empty if none).
    pub fn parts(&self) -> (&'static str, &'static [u8]) {
        match self {
            SoundError::NoDevice(code) => ("cannot open the sound device", reason(*code)),
            SoundError::Refused => ("the sound device refuses 16-bit stereo", b""),
            SoundError::NoMemory => ("cannot allocate the sound buffers", b""),
            SoundError::Write(0) => ("the sound device stopped playing", b""),
            SoundError::Write(code) => ("the sound device failed", reason(*code)),
        }
    }
}

/// winmm's error codes that a user can act on, in words.
fn reason(code: u32) -> &'static [u8] {
    match code {
        MMSYSERR_BADDEVICEID | MMSYSERR_NODRIVER => b"no sound device is installed",
        MMSYSERR_ALLOCATED => b"the device is in use",
        MMSYSERR_NOMEM => b"out of memory",
        _ => b"",
    }
}

/// What the device reads from: the headers and their frames, on the heap.
#[repr(C)]
struct Ring {
    headers: [WAVEHDR; BUFFERS],
    frames: [[[i16; 2]; MAX_PERIOD]; BUFFERS],
}

/// An open playback device.
pub struct Pcm {
    device: HWAVEOUT,
    /// Signalled by the device each time it finishes a buffer.
    event: HANDLE,
    ring: *mut Ring,
    /// Frames per buffer.
    period: usize,
    /// The buffer being filled, and how many frames it holds.
    next: usize,
    filled: usize,
    /// Which buffers were handed to the device (and are still prepared).
    queued: [bool; BUFFERS],
    /// Frames written so far, handed over or not.
    written: u64,
    /// Frames played: the device's 32-bit position, unwrapped.
    played: u64,
    position: u32,
    underruns: u32,
}

// SAFETY: the device, event and ring are used from one thread at a time (they
// move with `Pcm`); winmm's own thread only reads the ring and sets its flags.
unsafe impl Send for Pcm {}

impl Pcm {
    /// Opens the default device for 16-bit stereo at `rate` frames per
    /// second, with about `latency_us` microseconds of buffer.
    pub fn open(rate: u32, latency_us: u32) -> Result<Pcm, SoundError> {
        let period = (rate as u64 * latency_us as u64 / 1_000_000 / BUFFERS as u64) as usize;
        let period = period.clamp(MIN_PERIOD, MAX_PERIOD);
        let format = WAVEFORMATEX {
            wFormatTag: WAVE_FORMAT_PCM as u16,
            nChannels: 2,
            nSamplesPerSec: rate,
            nAvgBytesPerSec: rate * FRAME_BYTES,
            nBlockAlign: FRAME_BYTES as u16,
            wBitsPerSample: 16,
            cbSize: 0,
        };
        // SAFETY: plain kernel calls; every handle made is closed on the
        // failure paths below, or by `Drop` once `Pcm` exists.
        unsafe {
            // Auto-reset, not signalled, unnamed.
            let event = CreateEventW(null(), 0, 0, null());
            if event.is_null() {
                return Err(SoundError::NoMemory);
            }
            let ring = HeapAlloc(GetProcessHeap(), HEAP_ZERO_MEMORY, size_of::<Ring>()).cast::<Ring>();
            if ring.is_null() {
                CloseHandle(event);
                return Err(SoundError::NoMemory);
            }
            let mut device = null_mut();
            let e = waveOutOpen(&mut device, WAVE_MAPPER, &format, event as usize, 0, CALLBACK_EVENT);
            if e != MMSYSERR_NOERROR {
                HeapFree(GetProcessHeap(), 0, ring.cast());
                CloseHandle(event);
                return Err(if e == WAVERR_BADFORMAT { SoundError::Refused } else { SoundError::NoDevice(e) });
            }
            Ok(Pcm { device, event, ring, period, next: 0, filled: 0, queued: [false; BUFFERS], written: 0, played: 0, position: 0, underruns: 0 })
        }
    }

    /// Writes all of `frames`, waiting while every buffer is with the device.
    pub fn write(&mut self, mut frames: &[[i16; 2]]) -> Result<(), SoundError> {
        while !frames.is_empty() {
            if self.filled == 0 {
                self.reclaim(self.next)?;
            }
            let n = frames.len().min(self.period - self.filled);
            // SAFETY: buffer `next` is not with the device (reclaimed above,
            // or filled by this thread since); the range lies within it.
            unsafe {
                let buffer = addr_of_mut!((*self.ring).frames[self.next]).cast::<[i16; 2]>();
                core::ptr::copy_nonoverlapping(frames.as_ptr(), buffer.add(self.filled), n);
            }
            self.filled += n;
            self.written += n as u64;
            frames = &frames[n..];
            if self.filled == self.period {
                self.submit()?;
            }
        }
        Ok(())
    }

    /// How many times the device has run dry (and been restarted) so far.
    pub fn underruns(&self) -> u32 {
        self.underruns
    }

    /// Frames written but not yet heard (0 when the device cannot say).
    pub fn delay(&mut self) -> u64 {
        let mut time = MMTIME { wType: TIME_SAMPLES, ..MMTIME::default() };
        // SAFETY: an open device and an MMTIME of the size given.
        let e = unsafe { waveOutGetPosition(self.device, &mut time, size_of::<MMTIME>() as u32) };
        if e != MMSYSERR_NOERROR {
            return 0;
        }
        // A device may answer in another unit than the one asked.
        // SAFETY: every member of the union is a u32 but the two not asked for.
        let frames = unsafe {
            match time.wType {
                TIME_SAMPLES => time.u.sample,
                TIME_BYTES => time.u.cb / FRAME_BYTES,
                _ => return 0,
            }
        };
        self.played += frames.wrapping_sub(self.position) as u64;
        self.position = frames;
        self.written.saturating_sub(self.played)
    }

    /// Waits until everything written has been played.
    pub fn drain(&mut self) {
        if self.filled > 0 && self.submit().is_err() {
            return;
        }
        for i in 0..BUFFERS {
            if self.reclaim(i).is_err() {
                return;
            }
        }
    }

    /// Hands the buffer being filled to the device; the next one is filled
    /// from then on. Finding no buffer still playing means the device ran dry.
    fn submit(&mut self) -> Result<(), SoundError> {
        let bytes = (self.filled * FRAME_BYTES as usize) as u32;
        let playing = (0..BUFFERS).any(|i| self.queued[i] && !self.done(i));
        if !playing && self.written > self.filled as u64 {
            self.underruns += 1;
        }
        let i = self.next;
        // SAFETY: header `i` is not with the device (see `write`); it points
        // at its own frames, which stay allocated until `Drop`.
        unsafe {
            let header = addr_of_mut!((*self.ring).headers[i]);
            header.write(WAVEHDR {
                lpData: addr_of_mut!((*self.ring).frames[i]).cast(),
                dwBufferLength: bytes,
                ..WAVEHDR::default()
            });
            let e = waveOutPrepareHeader(self.device, header, size_of::<WAVEHDR>() as u32);
            if e != MMSYSERR_NOERROR {
                return Err(SoundError::Write(e));
            }
            self.queued[i] = true;
            let e = waveOutWrite(self.device, header, size_of::<WAVEHDR>() as u32);
            if e != MMSYSERR_NOERROR {
                return Err(SoundError::Write(e));
            }
        }
        self.next = (i + 1) % BUFFERS;
        self.filled = 0;
        Ok(())
    }

    /// Whether the device has finished buffer `i`.
    fn done(&self, i: usize) -> bool {
        // SAFETY: the header lives in the ring; winmm's thread sets this flag
        // as it finishes, hence the volatile read. Headers are 48 bytes in an
        // 8-byte-aligned block and the flags sit at offset 24: aligned.
        unsafe { addr_of!((*self.ring).headers[i].dwFlags).read_volatile() & WHDR_DONE != 0 }
    }

    /// Waits until the device is done with buffer `i`, and takes it back.
    fn reclaim(&mut self, i: usize) -> Result<(), SoundError> {
        if !self.queued[i] {
            return Ok(());
        }
        let mut waited = 0;
        while !self.done(i) {
            if waited >= STALL_MS {
                return Err(SoundError::Write(0));
            }
            // SAFETY: a valid event handle. A signal for another buffer, or
            // none within the time, just means looking again.
            unsafe { WaitForSingleObject(self.event, WAKE_MS) };
            waited += WAKE_MS;
        }
        // SAFETY: the device is done with the header, prepared by `submit`.
        let e = unsafe { waveOutUnprepareHeader(self.device, addr_of_mut!((*self.ring).headers[i]), size_of::<WAVEHDR>() as u32) };
        self.queued[i] = false;
        if e != MMSYSERR_NOERROR { Err(SoundError::Write(e)) } else { Ok(()) }
    }
}

impl crate::writer::Device for Pcm {
    fn write(&mut self, frames: &[[i16; 2]]) -> Result<(), SoundError> {
        Pcm::write(self, frames)
    }
    fn delay(&mut self) -> u64 {
        Pcm::delay(self)
    }
    fn underruns(&self) -> u32 {
        Pcm::underruns(self)
    }
    fn drain(&mut self) {
        Pcm::drain(self)
    }
}

impl Drop for Pcm {
    fn drop(&mut self) {
        // SAFETY: reset returns every buffer to us (marked done), so each
        // prepared header can be unprepared before the device is closed and
        // the ring freed; every handle is closed once.
        unsafe {
            waveOutReset(self.device);
            for i in 0..BUFFERS {
                if self.queued[i] {
                    waveOutUnprepareHeader(self.device, addr_of_mut!((*self.ring).headers[i]), size_of::<WAVEHDR>() as u32);
                }
            }
            waveOutClose(self.device);
            CloseHandle(self.event);
            HeapFree(GetProcessHeap(), 0, self.ring.cast());
        }
    }
}
