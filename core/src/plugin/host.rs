//! The host callbacks a plugin calls during an evaluation: log, cancelled, parallel_for,
//! errors, text and outputs.

use std::ffi::c_void;

use specgraph_plugin_sdk::abi::*;

use super::marshal::CallState;

pub(super) fn state<'a>(ctx: *mut c_void) -> &'a CallState<'a> {
    // SAFETY: `ctx` is always the &CallState the host passed in SgHost for this call.
    unsafe { &*(ctx as *const CallState) }
}

extern "C" fn host_log(ctx: *mut c_void, level: u32, msg: SgStr) {
    let st = state(ctx);
    // SAFETY: the plugin passes a valid string for the callback's duration.
    let text = unsafe { msg.as_str() }.unwrap_or("<non-UTF-8 message>");
    if let Some(c) = st.ctx {
        match level {
            0 | 1 => c.note(text),
            _ => c.warn(text),
        }
    }
}

extern "C" fn host_cancelled(ctx: *mut c_void) -> bool {
    state(ctx).ctx.is_some_and(|c| c.cancelled())
}

pub(super) struct SendPtr(*mut c_void);

// SAFETY: the SDK guarantees the pointee (its closure) is Sync.
unsafe impl Send for SendPtr {}

unsafe impl Sync for SendPtr {}

impl SendPtr {
    pub(super) fn get(&self) -> *mut c_void {
        self.0
    }
}

extern "C" fn host_parallel_for(_ctx: *mut c_void, n: usize, body: ForBodyFn, user: *mut c_void) {
    use rayon::prelude::*;
    let user = SendPtr(user);
    let user = &user;
    (0..n).into_par_iter().for_each(|i| body(user.get(), i));
}

extern "C" fn host_set_error(ctx: *mut c_void, msg: SgStr, line: u32, col: u32) {
    let st = state(ctx);
    // SAFETY: valid for the callback's duration.
    let text = unsafe { msg.as_str() }
        .unwrap_or("<non-UTF-8 message>")
        .to_string();
    if let Ok(mut e) = st.error.lock() {
        *e = Some((text, line, col));
    }
}

extern "C" fn host_set_text(ctx: *mut c_void, text: SgStr) {
    let st = state(ctx);
    // SAFETY: valid for the callback's duration.
    if let Ok(t) = unsafe { text.as_str() } {
        if let Ok(mut slot) = st.text.lock() {
            *slot = Some(t.to_string());
        }
    }
}

extern "C" fn host_alloc_output(ctx: *mut c_void, spec: *const SgOutputSpec) -> *mut c_void {
    let st = state(ctx);
    // SAFETY: the plugin passes a valid spec.
    match unsafe { st.read_spec(spec) } {
        Ok((o, len)) if o.dtype == DTYPE_F32 => {
            let mut buf = vec![0.0f32; len].into_boxed_slice();
            let p = buf.as_mut_ptr() as *mut c_void;
            if let Ok(mut a) = st.allocated.lock() {
                a.push((o, buf));
                return p;
            }
            std::ptr::null_mut()
        }
        Ok((o, _)) => {
            st.fail(format!(
                "output `{}`: host buffers are for images only",
                o.port
            ));
            std::ptr::null_mut()
        }
        Err(e) => {
            st.fail(e);
            std::ptr::null_mut()
        }
    }
}

extern "C" fn host_put_output(
    ctx: *mut c_void,
    spec: *const SgOutputSpec,
    data: *const c_void,
    release: ReleaseFn,
    release_ctx: *mut c_void,
) -> bool {
    let st = state(ctx);
    let result = (|| -> Result<(), String> {
        // SAFETY: the plugin passes a valid spec and a buffer of the spec's shape and dtype.
        let (o, len) = unsafe { st.read_spec(spec) }?;
        if len > 0 && data.is_null() {
            return Err(format!("output `{}` has no data", o.port));
        }
        let value = if o.dtype == DTYPE_F32 {
            let v = if len == 0 {
                Vec::new()
            } else {
                unsafe { std::slice::from_raw_parts(data as *const f32, len) }.to_vec()
            };
            st.to_value(&o, Some(v), None)?
        } else {
            let v = if len == 0 {
                Vec::new()
            } else {
                unsafe { std::slice::from_raw_parts(data as *const f64, len) }.to_vec()
            };
            st.to_value(&o, None, Some(v))?
        };
        st.put(&o.port, value)
    })();
    release(release_ctx);
    match result {
        Ok(()) => true,
        Err(e) => {
            st.fail(e);
            false
        }
    }
}

pub(super) fn host_table(st: &CallState) -> SgHost {
    SgHost {
        ctx: st as *const CallState as *mut c_void,
        log: host_log,
        cancelled: host_cancelled,
        parallel_for: host_parallel_for,
        set_error: host_set_error,
        set_text: host_set_text,
        alloc_output: host_alloc_output,
        put_output: host_put_output,
    }
}
