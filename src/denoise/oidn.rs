//! The one module that talks to a native library: Intel Open Image
//! Denoise 2.x's C API, loaded at run time with `libloading` (the default
//! build links nothing). Thirteen functions of `OpenImageDenoise/oidn.h`,
//! each `unsafe` block with the invariant it relies on. Everything else of
//! dofray stays `#![forbid(unsafe_code)]`-clean.
//!
//! Handles (`OIDNDevice`, `OIDNFilter`) are opaque pointers owned by
//! [`Device`], released on drop. A device keeps its filters between
//! calls (one per [`FilterKey`], for one image size): OIDN commits a
//! filter whose images only changed pointers at no cost, so a sequence
//! of frames or the viewer's passes pay for the filter's setup (its
//! weights, its scratch memory) once. Images are shared (no copy): OIDN
//! reads the caller's `&[Vec3]` (three packed `f32`, the
//! `OIDN_FORMAT_FLOAT3` layout) and writes the output slice, whose
//! lifetime the borrow of [`Device::run`] spans.
#![allow(unsafe_code)]

use glam::Vec3;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;
use std::sync::Arc;

type DeviceHandle = *mut c_void;
type FilterHandle = *mut c_void;

/// `OIDN_DEVICE_TYPE_CPU`: the CPU device, deterministic for a given
/// thread count (`numThreads`).
const DEVICE_TYPE_CPU: c_int = 1;
/// `OIDN_FORMAT_FLOAT3`.
const FORMAT_FLOAT3: c_int = 3;
/// `OIDN_ERROR_NONE`.
const ERROR_NONE: c_int = 0;

/// The C functions dofray calls, resolved once from the library.
#[derive(Clone, Copy)]
struct Api {
    new_device: unsafe extern "C" fn(c_int) -> DeviceHandle,
    commit_device: unsafe extern "C" fn(DeviceHandle),
    release_device: unsafe extern "C" fn(DeviceHandle),
    set_device_int: unsafe extern "C" fn(DeviceHandle, *const c_char, c_int),
    get_device_int: unsafe extern "C" fn(DeviceHandle, *const c_char) -> c_int,
    get_device_error: unsafe extern "C" fn(DeviceHandle, *mut *const c_char) -> c_int,
    new_filter: unsafe extern "C" fn(DeviceHandle, *const c_char) -> FilterHandle,
    set_shared_filter_image: unsafe extern "C" fn(
        FilterHandle,
        *const c_char,
        *mut c_void,
        c_int,
        usize,
        usize,
        usize,
        usize,
        usize,
    ),
    set_filter_bool: unsafe extern "C" fn(FilterHandle, *const c_char, bool),
    set_filter_int: unsafe extern "C" fn(FilterHandle, *const c_char, c_int),
    commit_filter: unsafe extern "C" fn(FilterHandle),
    execute_filter: unsafe extern "C" fn(FilterHandle),
    release_filter: unsafe extern "C" fn(FilterHandle),
}

/// A loaded OIDN library and its functions.
pub struct Oidn {
    api: Api,
    /// Keeps the code the function pointers of `api` point into mapped
    /// (shared with every [`Device`]).
    lib: Arc<libloading::Library>,
}

impl Oidn {
    /// Loads the library at `path` (a file path, or a bare file name the
    /// system's loader searches) and resolves the functions; the error is
    /// the loader's message.
    pub fn load(path: &Path) -> Result<Oidn, String> {
        // SAFETY: loading runs the library's initialisers. OIDN's are
        // those of a C++ shared library (static constructors, TBB's
        // loader); dofray loads it once per process, from the main or a
        // worker thread, which its documentation allows.
        let lib = unsafe { libloading::Library::new(path) }.map_err(|e| e.to_string())?;
        let api = Api {
            new_device: sym(&lib, "oidnNewDevice")?,
            commit_device: sym(&lib, "oidnCommitDevice")?,
            release_device: sym(&lib, "oidnReleaseDevice")?,
            set_device_int: sym(&lib, "oidnSetDeviceInt")?,
            get_device_int: sym(&lib, "oidnGetDeviceInt")?,
            get_device_error: sym(&lib, "oidnGetDeviceError")?,
            new_filter: sym(&lib, "oidnNewFilter")?,
            set_shared_filter_image: sym(&lib, "oidnSetSharedFilterImage")?,
            set_filter_bool: sym(&lib, "oidnSetFilterBool")?,
            set_filter_int: sym(&lib, "oidnSetFilterInt")?,
            commit_filter: sym(&lib, "oidnCommitFilter")?,
            execute_filter: sym(&lib, "oidnExecuteFilter")?,
            release_filter: sym(&lib, "oidnReleaseFilter")?,
        };
        Ok(Oidn {
            api,
            lib: Arc::new(lib),
        })
    }

    /// A committed CPU device using `threads` threads (0: OIDN's choice).
    pub fn cpu_device(&self, threads: u32) -> Result<Device, String> {
        // SAFETY: oidnNewDevice takes a device type by value and returns a
        // handle or null; null is checked before any use.
        let handle = unsafe { (self.api.new_device)(DEVICE_TYPE_CPU) };
        if handle.is_null() {
            return Err("the library created no CPU device".into());
        }
        let device = Device {
            api: self.api,
            _lib: self.lib.clone(),
            handle,
            threads,
            filters: Vec::new(),
        };
        if threads > 0 {
            device.set_int("numThreads", threads.min(c_int::MAX as u32) as c_int);
        }
        // SAFETY: a live handle (owned by `device`).
        unsafe { (self.api.commit_device)(handle) };
        device.check()?;
        Ok(device)
    }
}

/// The function `name` of `lib`, as the type `T` its field in [`Api`]
/// declares.
fn sym<T: Copy>(lib: &libloading::Library, name: &str) -> Result<T, String> {
    let c = cname(name);
    // SAFETY: `T` is the function's type as OpenImageDenoise/oidn.h (2.x)
    // declares it, transcribed in `Api`; the pointer is used only while
    // the library stays loaded (`Oidn` and every `Device` hold it).
    let s = unsafe { lib.get::<T>(c.as_bytes_with_nul()) };
    s.map(|s| *s)
        .map_err(|e| format!("{name} is missing ({e})"))
}

/// A NUL-terminated parameter name (names are ASCII literals).
fn cname(name: &str) -> CString {
    CString::new(name).expect("parameter names have no NUL")
}

/// What makes an `RT` filter: its image size and settings, and the names
/// of the images it is given (each run of one key sets all of them).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct FilterKey {
    pub width: usize,
    pub height: usize,
    /// `hdr`: the color image is linear HDR radiance.
    pub hdr: bool,
    /// `cleanAux`: the albedo and normal images are noise-free.
    pub clean_aux: bool,
    /// `quality` (`OIDN_QUALITY_*`).
    pub quality: c_int,
    /// The input images' names (`color`, `albedo`, `normal`), in order.
    pub inputs: Vec<&'static str>,
}

/// An OIDN device and the filters it keeps, released on drop (filters
/// first).
pub struct Device {
    api: Api,
    /// Keeps the library mapped while the handles live.
    _lib: Arc<libloading::Library>,
    handle: DeviceHandle,
    /// The `numThreads` it was created with (0: OIDN's choice).
    pub threads: u32,
    /// Filters of the last image size, by key.
    filters: Vec<(FilterKey, FilterHandle)>,
}

// SAFETY: OIDN's API may be called from any thread; calls on one device
// must not race, which `&mut self` on every method that runs a filter and
// the owner's lock (`Denoiser`) ensure. The handles are not tied to the
// thread that created them.
unsafe impl Send for Device {}

/// One image of a filter run: its parameter name and pixels.
pub enum Image<'a> {
    /// `color`, `albedo` or `normal`: read.
    Input(&'static str, &'a [Vec3]),
    /// `output`: written.
    Output(&'a mut [Vec3]),
}

impl Device {
    fn set_int(&self, name: &str, v: c_int) {
        let n = cname(name);
        // SAFETY: a live handle and a NUL-terminated name that outlives
        // the call (OIDN copies what it keeps).
        unsafe { (self.api.set_device_int)(self.handle, n.as_ptr(), v) }
    }

    /// An integer parameter of the device (`versionMajor`, `version`,
    /// `numThreads`, …).
    pub fn get_int(&self, name: &str) -> i64 {
        let n = cname(name);
        // SAFETY: as for `set_int`.
        i64::from(unsafe { (self.api.get_device_int)(self.handle, n.as_ptr()) })
    }

    /// The device's first error since the last check, as its message.
    pub fn check(&self) -> Result<(), String> {
        let mut msg: *const c_char = std::ptr::null();
        // SAFETY: a live handle and a valid out-pointer; the message OIDN
        // writes is a NUL-terminated string owned by the device, valid
        // until the next call on it, and copied at once.
        let code = unsafe { (self.api.get_device_error)(self.handle, &mut msg) };
        if code == ERROR_NONE {
            return Ok(());
        }
        let text = if msg.is_null() {
            String::new()
        } else {
            // SAFETY: see above.
            unsafe { CStr::from_ptr(msg) }
                .to_string_lossy()
                .into_owned()
        };
        Err(format!("OIDN error {code}: {text}"))
    }

    /// The filter of `key`, made (an `RT` filter with the key's settings)
    /// the first time; the filters of another image size are released.
    fn filter(&mut self, key: &FilterKey) -> Result<FilterHandle, String> {
        if let Some((_, h)) = self.filters.iter().find(|(k, _)| k == key) {
            return Ok(*h);
        }
        if self
            .filters
            .iter()
            .any(|(k, _)| (k.width, k.height) != (key.width, key.height))
        {
            self.release_filters();
        }
        let n = cname("RT");
        // SAFETY: a live handle and a NUL-terminated type name; the result
        // is a handle or null, checked.
        let handle = unsafe { (self.api.new_filter)(self.handle, n.as_ptr()) };
        self.check()?;
        if handle.is_null() {
            return Err("the library created no RT filter".into());
        }
        self.filters.push((key.clone(), handle));
        let set_bool = |name: &str, v: bool| {
            let n = cname(name);
            // SAFETY: a live filter handle and a NUL-terminated name.
            unsafe { (self.api.set_filter_bool)(handle, n.as_ptr(), v) }
        };
        set_bool("hdr", key.hdr);
        set_bool("cleanAux", key.clean_aux);
        let q = cname("quality");
        // SAFETY: as for `set_bool`.
        unsafe { (self.api.set_filter_int)(handle, q.as_ptr(), key.quality) };
        Ok(handle)
    }

    fn release_filters(&mut self) {
        for (_, h) in self.filters.drain(..) {
            // SAFETY: a live filter handle of this device, released once
            // (removed from the list).
            unsafe { (self.api.release_filter)(h) }
        }
    }

    /// Runs the filter of `key` over `images` (the key's inputs in its
    /// order, then the output; `width × height` pixels each, row major),
    /// blocking until the output is written; OIDN's error if any.
    pub fn run(&mut self, key: &FilterKey, images: &mut [Image<'_>]) -> Result<(), String> {
        let names: Vec<&str> = images
            .iter()
            .filter_map(|i| match i {
                Image::Input(n, _) => Some(*n),
                Image::Output(_) => None,
            })
            .collect();
        assert_eq!(names, key.inputs, "the images are the key's inputs");
        let filter = self.filter(key)?;
        let n = key.width * key.height;
        for image in images.iter_mut() {
            let (name, ptr, len) = match image {
                Image::Input(name, px) => (*name, px.as_ptr() as *mut c_void, px.len()),
                Image::Output(px) => ("output", px.as_mut_ptr() as *mut c_void, px.len()),
            };
            assert_eq!(len, n, "image '{name}' is not {}x{}", key.width, key.height);
            let cn = cname(name);
            // SAFETY: `ptr` points to `n` packed Vec3 (3 × f32, FLOAT3
            // with byte strides 0 = packed), borrowed by `images` for this
            // whole call; inputs are only read by OIDN (the cast to *mut
            // is the C signature's), the output is exclusively borrowed.
            // OIDN keeps the pointer after the call but reads it only in
            // commit and execute, and every image of the key is set again
            // before the next commit of this filter.
            unsafe {
                (self.api.set_shared_filter_image)(
                    filter,
                    cn.as_ptr(),
                    ptr,
                    FORMAT_FLOAT3,
                    key.width,
                    key.height,
                    0,
                    0,
                    0,
                )
            };
        }
        // SAFETY: a live handle whose images were all set above and stay
        // borrowed until this function returns; the CPU device executes
        // synchronously.
        unsafe { (self.api.commit_filter)(filter) };
        self.check()?;
        // SAFETY: as above.
        unsafe { (self.api.execute_filter)(filter) };
        self.check()
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        self.release_filters();
        // SAFETY: the handle is live and released once, after its filters.
        unsafe { (self.api.release_device)(self.handle) }
    }
}
