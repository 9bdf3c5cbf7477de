//! The one module that talks to a native library: Intel Open Image
//! Denoise 2.x's C API, loaded at run time with `libloading` (the default
//! build links nothing). Thirteen functions of `OpenImageDenoise/oidn.h`,
//! each `unsafe` block with the invariant it relies on. Everything else of
//! dofray stays `#![forbid(unsafe_code)]`-clean.
//!
//! Handles (`OIDNDevice`, `OIDNFilter`) are opaque pointers owned by
//! [`Device`] and [`Filter`], released on drop; images are shared (no
//! copy): OIDN reads the caller's `&[Vec3]` (three packed `f32`, the
//! `OIDN_FORMAT_FLOAT3` layout) and writes the output slice, whose
//! lifetime the borrow of [`Filter::execute`] spans.
#![allow(unsafe_code)]

use glam::Vec3;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;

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
    /// Keeps the code the function pointers of `api` point into mapped.
    _lib: libloading::Library,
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
        Ok(Oidn { api, _lib: lib })
    }

    /// A committed CPU device using `threads` threads (0: OIDN's choice).
    pub fn cpu_device(&self, threads: u32) -> Result<Device<'_>, String> {
        // SAFETY: oidnNewDevice takes a device type by value and returns a
        // handle or null; null is checked before any use.
        let handle = unsafe { (self.api.new_device)(DEVICE_TYPE_CPU) };
        if handle.is_null() {
            return Err("the library created no CPU device".into());
        }
        let device = Device { oidn: self, handle };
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
    // the library stays loaded (`Oidn` holds it).
    let s = unsafe { lib.get::<T>(c.as_bytes_with_nul()) };
    s.map(|s| *s)
        .map_err(|e| format!("{name} is missing ({e})"))
}

/// A NUL-terminated parameter name (names are ASCII literals).
fn cname(name: &str) -> CString {
    CString::new(name).expect("parameter names have no NUL")
}

/// An OIDN device, released on drop.
pub struct Device<'a> {
    oidn: &'a Oidn,
    handle: DeviceHandle,
}

impl Device<'_> {
    fn set_int(&self, name: &str, v: c_int) {
        let n = cname(name);
        // SAFETY: a live handle and a NUL-terminated name that outlives
        // the call (OIDN copies what it keeps).
        unsafe { (self.oidn.api.set_device_int)(self.handle, n.as_ptr(), v) }
    }

    /// An integer parameter of the device (`versionMajor`, `version`,
    /// `numThreads`, …).
    pub fn get_int(&self, name: &str) -> i64 {
        let n = cname(name);
        // SAFETY: as for `set_int`.
        i64::from(unsafe { (self.oidn.api.get_device_int)(self.handle, n.as_ptr()) })
    }

    /// The device's first error since the last check, as its message.
    pub fn check(&self) -> Result<(), String> {
        let mut msg: *const c_char = std::ptr::null();
        // SAFETY: a live handle and a valid out-pointer; the message OIDN
        // writes is a NUL-terminated string owned by the device, valid
        // until the next call on it, and copied at once.
        let code = unsafe { (self.oidn.api.get_device_error)(self.handle, &mut msg) };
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

    /// A new `RT` filter (the generic ray-tracing denoiser).
    pub fn rt_filter(&self) -> Result<Filter<'_>, String> {
        let n = cname("RT");
        // SAFETY: a live handle and a NUL-terminated type name; the result
        // is a handle or null, checked.
        let handle = unsafe { (self.oidn.api.new_filter)(self.handle, n.as_ptr()) };
        self.check()?;
        if handle.is_null() {
            return Err("the library created no RT filter".into());
        }
        Ok(Filter {
            device: self,
            handle,
        })
    }
}

impl Drop for Device<'_> {
    fn drop(&mut self) {
        // SAFETY: the handle is live and released once; filters borrow the
        // device, so none outlives it.
        unsafe { (self.oidn.api.release_device)(self.handle) }
    }
}

/// An OIDN filter, released on drop.
pub struct Filter<'a> {
    device: &'a Device<'a>,
    handle: FilterHandle,
}

/// One image of a filter: its parameter name and pixels.
pub enum Image<'a> {
    /// `color`, `albedo` or `normal`: read.
    Input(&'static str, &'a [Vec3]),
    /// `output`: written.
    Output(&'a mut [Vec3]),
}

impl Filter<'_> {
    /// Sets a bool parameter (`hdr`, `cleanAux`).
    pub fn set_bool(&self, name: &str, v: bool) {
        let n = cname(name);
        // SAFETY: a live handle and a NUL-terminated name.
        unsafe { (self.device.oidn.api.set_filter_bool)(self.handle, n.as_ptr(), v) }
    }

    /// Sets an int parameter (`quality`).
    pub fn set_int(&self, name: &str, v: i32) {
        let n = cname(name);
        // SAFETY: as for `set_bool`.
        unsafe { (self.device.oidn.api.set_filter_int)(self.handle, n.as_ptr(), v) }
    }

    /// Runs the filter over `images` (`width × height` pixels each, row
    /// major), blocking until the output is written; OIDN's error if any.
    pub fn execute(
        &self,
        width: usize,
        height: usize,
        images: &mut [Image<'_>],
    ) -> Result<(), String> {
        let n = width * height;
        for image in images.iter_mut() {
            let (name, ptr, len) = match image {
                Image::Input(name, px) => (*name, px.as_ptr() as *mut c_void, px.len()),
                Image::Output(px) => ("output", px.as_mut_ptr() as *mut c_void, px.len()),
            };
            assert_eq!(len, n, "image '{name}' is not {width}x{height}");
            let cn = cname(name);
            // SAFETY: `ptr` points to `n` packed Vec3 (3 × f32, FLOAT3
            // with byte strides 0 = packed), borrowed by `images` for this
            // whole call; inputs are only read by OIDN (the cast to *mut
            // is the C signature's), the output is exclusively borrowed.
            unsafe {
                (self.device.oidn.api.set_shared_filter_image)(
                    self.handle,
                    cn.as_ptr(),
                    ptr,
                    FORMAT_FLOAT3,
                    width,
                    height,
                    0,
                    0,
                    0,
                )
            };
        }
        // SAFETY: a live handle whose images were all set above and stay
        // borrowed until this function returns; the CPU device executes
        // synchronously.
        unsafe { (self.device.oidn.api.commit_filter)(self.handle) };
        self.device.check()?;
        // SAFETY: as above.
        unsafe { (self.device.oidn.api.execute_filter)(self.handle) };
        self.device.check()
    }
}

impl Drop for Filter<'_> {
    fn drop(&mut self) {
        // SAFETY: the handle is live and released once.
        unsafe { (self.device.oidn.api.release_filter)(self.handle) }
    }
}
