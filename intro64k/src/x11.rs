//! The window, through Xlib loaded at run time: `libX11.so.6` (and
//! `libXext.so.6` for MIT-SHM, when present) are opened with `dlopen` and the
//! few functions used are resolved into tables, so the executable needs
//! nothing but libc to start. Frames go to the server through a shared-memory
//! image when it can attach one, else through `XPutImage` in strips that fit
//! the request-size limit. Only what the intro needs: a title, `WM_CLASS`
//! and `_NET_WM_PID`, the close button, real key presses by keysym (neither
//! auto-repeat nor keys held since before the window opened), EWMH
//! fullscreen and resizes.

use crate::sys::{self, Mem, Message};
use core::ffi::{c_char, c_int, c_long, c_uint, c_ulong, c_void, CStr};
use core::ptr::{null, null_mut};
use core::sync::atomic::{AtomicBool, Ordering::Relaxed};

type Display = c_void;
type Xid = c_ulong;
type Atom = c_ulong;
pub type KeySym = c_ulong;
type Bool = c_int;

/// Xlib's `Visual`: what a pixel value means on this screen.
#[repr(C)]
struct Visual {
    ext_data: *mut c_void,
    visualid: c_ulong,
    class: c_int,
    red_mask: c_ulong,
    green_mask: c_ulong,
    blue_mask: c_ulong,
    bits_per_rgb: c_int,
    map_entries: c_int,
}

/// Xlib's `XImage`; only its layout and `destroy_image` are used.
#[repr(C)]
struct XImage {
    width: c_int,
    height: c_int,
    xoffset: c_int,
    format: c_int,
    data: *mut c_char,
    byte_order: c_int,
    bitmap_unit: c_int,
    bitmap_bit_order: c_int,
    bitmap_pad: c_int,
    depth: c_int,
    bytes_per_line: c_int,
    bits_per_pixel: c_int,
    red_mask: c_ulong,
    green_mask: c_ulong,
    blue_mask: c_ulong,
    obdata: *mut c_char,
    create_image: *mut c_void,
    destroy_image: unsafe extern "C" fn(*mut XImage) -> c_int,
    other_funcs: [*mut c_void; 4],
}

/// libXext's `XShmSegmentInfo`.
#[repr(C)]
struct ShmSegment {
    shmseg: Xid,
    shmid: c_int,
    shmaddr: *mut c_char,
    read_only: Bool,
}

/// The start every event shares (`XAnyEvent`).
#[repr(C)]
#[derive(Clone, Copy)]
struct AnyEvent {
    kind: c_int,
    serial: c_ulong,
    send_event: Bool,
    display: *mut Display,
    window: Xid,
}

/// `XKeyEvent`, up to the keycode.
#[repr(C)]
#[derive(Clone, Copy)]
struct KeyEvent {
    any: AnyEvent,
    root: Xid,
    subwindow: Xid,
    time: c_ulong,
    x: c_int,
    y: c_int,
    x_root: c_int,
    y_root: c_int,
    state: c_uint,
    keycode: c_uint,
}

#[repr(C)]
#[derive(Clone, Copy)]
struct ConfigureEvent {
    any: AnyEvent,
    window: Xid,
    x: c_int,
    y: c_int,
    width: c_int,
    height: c_int,
}

/// `XExposeEvent`; `count` is the number of exposures still to come.
#[repr(C)]
#[derive(Clone, Copy)]
struct ExposeEvent {
    any: AnyEvent,
    x: c_int,
    y: c_int,
    width: c_int,
    height: c_int,
    count: c_int,
}

#[repr(C)]
#[derive(Clone, Copy)]
struct ClientMessage {
    any: AnyEvent,
    message_type: Atom,
    format: c_int,
    data: [c_long; 5],
}

/// Xlib's `XEvent`: a union padded to 24 longs.
#[repr(C)]
union XEvent {
    kind: c_int,
    any: AnyEvent,
    key: KeyEvent,
    expose: ExposeEvent,
    configure: ConfigureEvent,
    client: ClientMessage,
    pad: [c_long; 24],
}

// Constants of X.h / Xlib.h.
const KEY_PRESS: c_int = 2;
const KEY_RELEASE: c_int = 3;
const FOCUS_IN: c_int = 9;
const EXPOSE: c_int = 12;
const CONFIGURE_NOTIFY: c_int = 22;
const CLIENT_MESSAGE: c_int = 33;
const KEY_PRESS_MASK: c_long = 1 << 0;
const KEY_RELEASE_MASK: c_long = 1 << 1;
const EXPOSURE_MASK: c_long = 1 << 15;
const STRUCTURE_NOTIFY_MASK: c_long = 1 << 17;
const FOCUS_CHANGE_MASK: c_long = 1 << 21;
const SUBSTRUCTURE_NOTIFY_MASK: c_long = 1 << 19;
const SUBSTRUCTURE_REDIRECT_MASK: c_long = 1 << 20;
const TRUE_COLOR: c_int = 4;
const Z_PIXMAP: c_int = 2;
const LSB_FIRST: c_int = 0;
const XA_CARDINAL: Atom = 6;
const XA_STRING: Atom = 31;
const PROP_MODE_REPLACE: c_int = 0;

// Keysyms of keysymdef.h.
pub const XK_ESCAPE: KeySym = 0xff1b;
pub const XK_F: KeySym = b'f' as KeySym;
pub const XK_W: KeySym = b'w' as KeySym;

/// Declares a table of C functions and its loader: `dlopen` the library,
/// `dlsym` every name; None if the library or any symbol is missing.
macro_rules! library {
    ($table:ident = $file:literal { $(fn $name:ident($($arg:ty),*) $(-> $ret:ty)?;)* }) => {
        #[allow(non_snake_case)]
        struct $table {
            $($name: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
        }

        impl $table {
            fn load() -> Option<$table> {
                // SAFETY: a NUL-terminated name; dlopen has no other preconditions.
                let lib = unsafe { sys::dlopen($file.as_ptr(), sys::RTLD_NOW) };
                if lib.is_null() {
                    return None;
                }
                Some($table {
                    // SAFETY: each symbol is the C function of that name in
                    // this library, whose prototype the table repeats.
                    $($name: unsafe {
                        let f = sys::dlsym(lib, concat!(stringify!($name), "\0").as_ptr().cast());
                        if f.is_null() {
                            return None;
                        }
                        core::mem::transmute::<*mut c_void, unsafe extern "C" fn($($arg),*) $(-> $ret)?>(f)
                    },)*
                })
            }
        }
    };
}

type ErrorHandler = unsafe extern "C" fn(*mut Display, *mut c_void) -> c_int;

library!(Xlib = c"libX11.so.6" {
    fn XOpenDisplay(*const c_char) -> *mut Display;
    fn XDefaultScreen(*mut Display) -> c_int;
    fn XRootWindow(*mut Display, c_int) -> Xid;
    fn XDefaultVisual(*mut Display, c_int) -> *mut Visual;
    fn XDefaultDepth(*mut Display, c_int) -> c_int;
    fn XDefaultGC(*mut Display, c_int) -> *mut c_void;
    fn XCreateSimpleWindow(*mut Display, Xid, c_int, c_int, c_uint, c_uint, c_uint, c_ulong, c_ulong) -> Xid;
    fn XStoreName(*mut Display, Xid, *const c_char) -> c_int;
    fn XInternAtom(*mut Display, *const c_char, Bool) -> Atom;
    fn XSetWMProtocols(*mut Display, Xid, *mut Atom, c_int) -> c_int;
    fn XSelectInput(*mut Display, Xid, c_long) -> c_int;
    fn XMapWindow(*mut Display, Xid) -> c_int;
    fn XPending(*mut Display) -> c_int;
    fn XNextEvent(*mut Display, *mut XEvent) -> c_int;
    fn XLookupKeysym(*mut XEvent, c_int) -> KeySym;
    fn XSendEvent(*mut Display, Xid, Bool, c_long, *mut XEvent) -> c_int;
    fn XCreateImage(*mut Display, *mut Visual, c_uint, c_int, c_int, *mut c_char, c_uint, c_uint, c_int, c_int) -> *mut XImage;
    fn XPutImage(*mut Display, Xid, *mut c_void, *mut XImage, c_int, c_int, c_int, c_int, c_uint, c_uint) -> c_int;
    fn XMaxRequestSize(*mut Display) -> c_long;
    fn XExtendedMaxRequestSize(*mut Display) -> c_long;
    fn XSync(*mut Display, Bool) -> c_int;
    fn XSetErrorHandler(Option<ErrorHandler>) -> Option<ErrorHandler>;
    fn XChangeProperty(*mut Display, Xid, Atom, Atom, c_int, c_int, *const u8, c_int) -> c_int;
    fn XQueryKeymap(*mut Display, *mut u8) -> c_int;
    fn XkbSetDetectableAutoRepeat(*mut Display, Bool, *mut Bool) -> Bool;
});

library!(Xext = c"libXext.so.6" {
    fn XShmQueryExtension(*mut Display) -> Bool;
    fn XShmCreateImage(*mut Display, *mut Visual, c_uint, c_int, *mut c_char, *mut ShmSegment, c_uint, c_uint) -> *mut XImage;
    fn XShmAttach(*mut Display, *mut ShmSegment) -> Bool;
    fn XShmDetach(*mut Display, *mut ShmSegment) -> Bool;
    fn XShmPutImage(*mut Display, Xid, *mut c_void, *mut XImage, c_int, c_int, c_int, c_int, c_uint, c_uint, Bool) -> Bool;
});

/// What happened to the window.
pub enum Event {
    /// The close button.
    Close,
    /// A key, as the keysym of its first level (lower case for letters).
    Key(KeySym),
    /// The window's contents were lost: present again.
    Expose,
    /// New size, see [`Window::size`].
    Resize,
}

/// Image memory: a segment shared with the server, or our own heap.
enum Pixels {
    Shared(Mem<ShmSegment>),
    /// Kept for the image, which points into it.
    Heap(#[allow(dead_code)] Mem<u32>),
}

/// The image frames are rendered into, of one size.
struct Canvas {
    image: *mut XImage,
    pixels: Pixels,
    width: u32,
    height: u32,
}

pub struct Window {
    x: Xlib,
    /// MIT-SHM, while the server accepts our segments.
    shm: Option<Xext>,
    display: *mut Display,
    root: Xid,
    window: Xid,
    visual: *mut Visual,
    depth: c_int,
    gc: *mut c_void,
    wm_delete: Atom,
    net_wm_state: Atom,
    fullscreen: Atom,
    /// Bytes one request may carry: the size of an `XPutImage` strip.
    request_bytes: usize,
    width: u32,
    height: u32,
    canvas: Option<Canvas>,
    /// Keys down, one bit per keycode (`XQueryKeymap`'s layout), read anew
    /// when the window gets the focus: a press of a key already down is its
    /// auto-repeat, or a key held since before, and does nothing.
    down: [u8; 32],
}

/// Set by the error handler while a segment is being attached.
static SHM_REFUSED: AtomicBool = AtomicBool::new(false);

unsafe extern "C" fn refuse_shm(_: *mut Display, _: *mut c_void) -> c_int {
    SHM_REFUSED.store(true, Relaxed);
    0
}

/// Creates and maps a `width × height` window titled "raytro" on `root`,
/// with its class, process id, close button and input; returns it and the
/// close button's atom.
///
/// # Safety
/// `display` is open on `x`, and `root` is a root window of it.
unsafe fn create(x: &Xlib, display: *mut Display, root: Xid, width: u32, height: u32) -> (Xid, Atom) {
    // SAFETY: Xlib calls with the open display and objects made on it;
    // strings are NUL-terminated (the caller's contract).
    unsafe {
        let window = (x.XCreateSimpleWindow)(display, root, 0, 0, width, height, 0, 0, 0);
        (x.XStoreName)(display, window, c"raytro".as_ptr());
        let atom = |name: &CStr| (x.XInternAtom)(display, name.as_ptr(), 0);
        // Instance and class, each NUL-terminated, as ICCCM has them.
        let class = b"raytro\0raytro\0";
        (x.XChangeProperty)(display, window, atom(c"WM_CLASS"), XA_STRING, 8, PROP_MODE_REPLACE, class.as_ptr(), class.len() as c_int);
        let pid = sys::getpid() as c_long;
        (x.XChangeProperty)(display, window, atom(c"_NET_WM_PID"), XA_CARDINAL, 32, PROP_MODE_REPLACE, (&raw const pid).cast(), 1);
        let mut wm_delete = atom(c"WM_DELETE_WINDOW");
        (x.XSetWMProtocols)(display, window, &mut wm_delete, 1);
        let input = KEY_PRESS_MASK | KEY_RELEASE_MASK | EXPOSURE_MASK | STRUCTURE_NOTIFY_MASK | FOCUS_CHANGE_MASK;
        (x.XSelectInput)(display, window, input);
        // Auto-repeat as presses alone, without a release between them.
        (x.XkbSetDetectableAutoRepeat)(display, 1, null_mut());
        (x.XMapWindow)(display, window);
        (window, wm_delete)
    }
}

impl Window {
    /// Opens the display named by `DISPLAY` and maps a `width × height`
    /// window titled "raytro". Errors name the problem.
    pub fn open(width: u32, height: u32) -> Result<Window, Message> {
        let x = Xlib::load().ok_or([b"cannot load libX11.so.6, the X client library" as &[u8], b"", b"", b""])?;
        // SAFETY: a NUL-terminated name.
        let name = unsafe { sys::getenv(c"DISPLAY".as_ptr()) };
        // SAFETY: a non-null getenv result is a NUL-terminated string.
        if name.is_null() || unsafe { *name } == 0 {
            return Err([b"no display: DISPLAY is not set", b"", b"", b""]);
        }
        // SAFETY: from here on, Xlib calls with the display they belong to
        // and objects made on it; strings are NUL-terminated.
        unsafe {
            let display = (x.XOpenDisplay)(null());
            if display.is_null() {
                return Err([b"no display: cannot open DISPLAY=", CStr::from_ptr(name).to_bytes(), b"", b""]);
            }
            let screen = (x.XDefaultScreen)(display);
            let visual = (x.XDefaultVisual)(display, screen);
            let depth = (x.XDefaultDepth)(display, screen);
            // The default visual of a screen of an open display is never null.
            let v = &*visual;
            if v.class != TRUE_COLOR || v.red_mask != 0xff0000 || v.green_mask != 0xff00 || v.blue_mask != 0xff || depth < 24 {
                return Err([b"the X display is not 24-bit TrueColor", b"", b"", b""]);
            }
            let root = (x.XRootWindow)(display, screen);
            let (window, wm_delete) = create(&x, display, root, width, height);
            let shm = Xext::load().filter(|e| (e.XShmQueryExtension)(display) != 0);
            // Both limits are in 4-byte units; 0 means no BIG-REQUESTS.
            let units = match (x.XExtendedMaxRequestSize)(display) {
                0 => (x.XMaxRequestSize)(display),
                n => n,
            };
            let atom = |name: &CStr| (x.XInternAtom)(display, name.as_ptr(), 0);
            Ok(Window {
                net_wm_state: atom(c"_NET_WM_STATE"),
                fullscreen: atom(c"_NET_WM_STATE_FULLSCREEN"),
                gc: (x.XDefaultGC)(display, screen),
                request_bytes: units as usize * 4,
                x,
                shm,
                display,
                root,
                window,
                visual,
                depth,
                wm_delete,
                width,
                height,
                canvas: None,
                down: [0; 32],
            })
        }
    }

    /// The size of the window as last configured.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// The next event of interest; with `wait`, sleeps until there is one,
    /// else None when none is queued.
    pub fn next_event(&mut self, wait: bool) -> Option<Event> {
        let d = self.display;
        loop {
            // SAFETY: Xlib calls on our display; the event is a full XEvent
            // and each variant is read only for its own event type.
            unsafe {
                if !wait && (self.x.XPending)(d) == 0 {
                    return None;
                }
                let mut e = XEvent { pad: [0; 24] };
                (self.x.XNextEvent)(d, &mut e);
                match e.kind {
                    FOCUS_IN => {
                        (self.x.XQueryKeymap)(d, self.down.as_mut_ptr());
                    }
                    KEY_PRESS | KEY_RELEASE => {
                        let code = e.key.keycode as usize & 255;
                        let (byte, bit) = (&mut self.down[code / 8], 1 << (code % 8));
                        let was_down = *byte & bit != 0;
                        if e.kind == KEY_RELEASE {
                            *byte &= !bit;
                        } else if !was_down {
                            *byte |= bit;
                            return Some(Event::Key((self.x.XLookupKeysym)(&mut e, 0)));
                        }
                    }
                    EXPOSE if e.expose.count == 0 => return Some(Event::Expose),
                    CONFIGURE_NOTIFY if e.configure.window == self.window => {
                        let (w, h) = (e.configure.width as u32, e.configure.height as u32);
                        if (w, h) != (self.width, self.height) {
                            (self.width, self.height) = (w, h);
                            return Some(Event::Resize);
                        }
                    }
                    CLIENT_MESSAGE if e.client.data[0] as Atom == self.wm_delete => return Some(Event::Close),
                    _ => {}
                }
            }
        }
    }

    /// Asks the window manager to make the window fullscreen, or to put it
    /// back at its earlier size (EWMH `_NET_WM_STATE`).
    pub fn set_fullscreen(&mut self, on: bool) {
        let message = ClientMessage {
            any: AnyEvent { kind: CLIENT_MESSAGE, serial: 0, send_event: 1, display: self.display, window: self.window },
            message_type: self.net_wm_state,
            format: 32,
            // Add or remove; the property; no second one; sent by an application.
            data: [on as c_long, self.fullscreen as c_long, 0, 1, 0],
        };
        let mut e = XEvent { pad: [0; 24] };
        e.client = message;
        let mask = SUBSTRUCTURE_REDIRECT_MASK | SUBSTRUCTURE_NOTIFY_MASK;
        // SAFETY: a complete client message to the root window of our display.
        unsafe {
            (self.x.XSendEvent)(self.display, self.root, 0, mask, &mut e);
            (self.x.XSync)(self.display, 0);
        }
    }

    /// The pixels of a `width × height` canvas (`0x00RRGGBB`, row-major), made
    /// anew when the size changes. Err if the server's image format is not
    /// 32-bit little-endian, which the engine's pixels are.
    pub fn canvas(&mut self, width: u32, height: u32) -> Result<&mut [u32], Message> {
        let c = match self.canvas.take() {
            Some(c) if (c.width, c.height) == (width, height) => c,
            old => {
                if let Some(old) = old {
                    self.release(old);
                }
                match self.shared_canvas(width, height) {
                    Some(c) => c,
                    None => self.heap_canvas(width, height)?,
                }
            }
        };
        // SAFETY: a canvas's image is live until `release`.
        let data = unsafe { (*c.image).data };
        self.canvas = Some(c);
        // SAFETY: the image data holds `width × height` pixels, owned by the
        // canvas, which stays until the next call (borrowing `self`).
        Ok(unsafe { core::slice::from_raw_parts_mut(data.cast(), (width * height) as usize) })
    }

    /// Sends the canvas to the window and waits until the server has it, so
    /// the next frame may overwrite the pixels.
    pub fn present(&mut self) {
        let Some(c) = &self.canvas else { return };
        let (d, w, gc) = (self.display, self.window, self.gc);
        // SAFETY: the canvas image is live and of its recorded size.
        unsafe {
            match (&c.pixels, &self.shm) {
                (Pixels::Shared(_), Some(shm)) => {
                    (shm.XShmPutImage)(d, w, gc, c.image, 0, 0, 0, 0, c.width, c.height, 0);
                }
                _ => {
                    // Request header and a BIG-REQUESTS length: 28 bytes.
                    let rows = (self.request_bytes.saturating_sub(28) / (c.width as usize * 4)).max(1) as u32;
                    let mut y = 0;
                    while y < c.height {
                        let n = rows.min(c.height - y);
                        (self.x.XPutImage)(d, w, gc, c.image, 0, y as c_int, 0, y as c_int, c.width, n);
                        y += n;
                    }
                }
            }
            (self.x.XSync)(d, 0);
        }
    }

    /// A canvas in a shared-memory segment, or None (no MIT-SHM, no memory,
    /// or the server cannot attach it: then MIT-SHM is off for good).
    fn shared_canvas(&mut self, width: u32, height: u32) -> Option<Canvas> {
        let shm = self.shm.as_ref()?;
        let d = self.display;
        let mut segment = Mem::new(1, || ShmSegment { shmseg: 0, shmid: -1, shmaddr: null_mut(), read_only: 0 })?;
        let info = segment.as_mut_ptr();
        // SAFETY: Xlib and System V calls on objects made here; every failure
        // path releases what was made before it.
        unsafe {
            let image = (shm.XShmCreateImage)(d, self.visual, self.depth as c_uint, Z_PIXMAP, null_mut(), info, width, height);
            if image.is_null() {
                return None;
            }
            if !pixel_format_fits(&*image, width) {
                ((*image).destroy_image)(image);
                return None;
            }
            let id = sys::shmget(sys::IPC_PRIVATE, (width * height * 4) as usize, sys::IPC_CREAT | 0o600);
            let addr = if id < 0 { usize::MAX as *mut c_void } else { sys::shmat(id, null(), 0) };
            if addr as usize == usize::MAX {
                if id >= 0 {
                    sys::shmctl(id, sys::IPC_RMID, null_mut());
                }
                ((*image).destroy_image)(image);
                return None;
            }
            (*info).shmid = id;
            (*info).shmaddr = addr.cast();
            (*image).data = addr.cast();
            SHM_REFUSED.store(false, Relaxed);
            let previous = (self.x.XSetErrorHandler)(Some(refuse_shm));
            (shm.XShmAttach)(d, info);
            (self.x.XSync)(d, 0);
            (self.x.XSetErrorHandler)(previous);
            // Both sides are attached (or the server never will be): the
            // segment goes away once both detach, even if we are killed.
            sys::shmctl(id, sys::IPC_RMID, null_mut());
            if SHM_REFUSED.load(Relaxed) {
                sys::shmdt(addr);
                ((*image).destroy_image)(image);
                self.shm = None;
                return None;
            }
            Some(Canvas { image, pixels: Pixels::Shared(segment), width, height })
        }
    }

    /// A canvas in our own memory, sent with plain `XPutImage`.
    fn heap_canvas(&mut self, width: u32, height: u32) -> Result<Canvas, Message> {
        let mut pixels = Mem::new((width * height) as usize, || 0u32).unwrap_or_else(|| sys::out_of_memory());
        // SAFETY: the image borrows `pixels`, which the canvas keeps alive.
        unsafe {
            let data = pixels.as_mut_ptr().cast();
            let image = (self.x.XCreateImage)(self.display, self.visual, self.depth as c_uint, Z_PIXMAP, 0, data, width, height, 32, 0);
            if image.is_null() {
                sys::out_of_memory();
            }
            if !pixel_format_fits(&*image, width) {
                (*image).data = null_mut();
                ((*image).destroy_image)(image);
                return Err([b"the X server's images are not 32-bit little-endian pixels", b"", b"", b""]);
            }
            Ok(Canvas { image, pixels: Pixels::Heap(pixels), width, height })
        }
    }

    /// Frees a canvas.
    fn release(&mut self, mut c: Canvas) {
        // SAFETY: the canvas's image and segment are live and freed once.
        unsafe {
            // Heap pixels are freed with the canvas, not by Xlib.
            if let (Pixels::Shared(segment), Some(shm)) = (&mut c.pixels, &self.shm) {
                (shm.XShmDetach)(self.display, segment.as_mut_ptr());
                (self.x.XSync)(self.display, 0);
                sys::shmdt((*c.image).data.cast());
            }
            (*c.image).data = null_mut();
            ((*c.image).destroy_image)(c.image);
        }
    }
}

/// Whether an image holds the engine's pixels as they are: 32 bits each,
/// little-endian, rows without padding.
fn pixel_format_fits(image: &XImage, width: u32) -> bool {
    image.bits_per_pixel == 32 && image.byte_order == LSB_FIRST && image.bytes_per_line as u32 == width * 4
}
