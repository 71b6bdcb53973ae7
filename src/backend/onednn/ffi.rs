//! The slice of oneDNN's v3 C API (`dnnl.h`) that gta1 uses, resolved at run time with `libloading` so that
//! building never needs oneDNN. Constants are the values of `dnnl_types.h` / `dnnl_common_types.h` (v3.x).

#![allow(non_camel_case_types)]

use std::ffi::{c_char, c_int, c_uint, c_void};

pub type dnnl_status_t = c_int;
pub type dnnl_dim_t = i64;
pub type dnnl_engine_t = *mut c_void;
pub type dnnl_stream_t = *mut c_void;
pub type dnnl_memory_desc_t = *mut c_void;
pub type const_dnnl_memory_desc_t = *const c_void;
pub type dnnl_memory_t = *mut c_void;
pub type dnnl_primitive_desc_t = *mut c_void;
pub type dnnl_primitive_t = *mut c_void;
pub type dnnl_primitive_attr_t = *mut c_void;
pub type dnnl_post_ops_t = *mut c_void;

pub const DNNL_SUCCESS: dnnl_status_t = 0;

// dnnl_data_type_t
pub const DNNL_F16: c_int = 1;
pub const DNNL_BF16: c_int = 2;
pub const DNNL_F32: c_int = 3;
pub const DNNL_S32: c_int = 4;
pub const DNNL_S8: c_int = 5;
pub const DNNL_U8: c_int = 6;

// dnnl_format_tag_t
pub const DNNL_FORMAT_TAG_ANY: c_int = 1;
pub const DNNL_A: c_int = 2;
pub const DNNL_AB: c_int = 3;
pub const DNNL_ABC: c_int = 4;
pub const DNNL_BA: c_int = 14;

// dnnl_alg_kind_t
pub const DNNL_ELTWISE_GELU_ERF: c_int = 49;
pub const DNNL_BINARY_ADD: c_int = 0x1fff0;
pub const DNNL_BINARY_MUL: c_int = 0x1fff1;

// dnnl_query_t
pub const DNNL_QUERY_IMPL_INFO_STR: c_int = 8;
pub const DNNL_QUERY_WEIGHTS_MD: c_int = 131;
pub const DNNL_QUERY_SCRATCHPAD_MD: c_int = 136;

/// `dnnl_scratchpad_mode_user`: the caller passes the scratch buffer, so one primitive can run on several
/// threads at once.
pub const DNNL_SCRATCHPAD_MODE_USER: c_int = 1;

pub const DNNL_CPU: c_int = 1;
pub const DNNL_STREAM_DEFAULT_FLAGS: c_uint = 1;

pub const DNNL_ARG_SRC: c_int = 1;
pub const DNNL_ARG_DST: c_int = 17;
pub const DNNL_ARG_WEIGHTS: c_int = 33;
pub const DNNL_ARG_BIAS: c_int = 41;
pub const DNNL_ARG_SCRATCHPAD: c_int = 80;
/// The second operand of a binary post-op, or'ed with [`dnnl_arg_post_op`].
pub const DNNL_ARG_SRC_1: c_int = 2;
/// Scales given at execution time, or'ed with the argument they scale.
pub const DNNL_ARG_ATTR_SCALES: c_int = 4096;
const DNNL_ARG_ATTR_MULTIPLE_POST_OP_BASE: c_int = 32768;

/// `DNNL_ARG_ATTR_MULTIPLE_POST_OP(index)`: the arguments of the post-op at `index` in the chain.
pub const fn dnnl_arg_post_op(index: usize) -> c_int {
    DNNL_ARG_ATTR_MULTIPLE_POST_OP_BASE * (index as c_int + 1)
}
pub const DNNL_ARG_FROM: c_int = DNNL_ARG_SRC;
pub const DNNL_ARG_TO: c_int = DNNL_ARG_DST;

/// `DNNL_MEMORY_ALLOCATE`: let the library allocate the buffer.
pub const DNNL_MEMORY_ALLOCATE: *mut c_void = usize::MAX as *mut c_void;

// dnnl_cpu_isa_t bits (each ISA includes the bits of the ones below it).
pub const DNNL_CPU_ISA_AVX2: c_int = 0x7;
pub const DNNL_CPU_ISA_AVX512_CORE: c_int = 0x27;
pub const DNNL_CPU_ISA_AVX512_CORE_BF16: c_int = 0xe7;
pub const DNNL_CPU_ISA_AVX512_CORE_AMX: c_int = 0xfef;
/// The VNNI bits: `avx2_vnni` = 0x17, `avx512_core_vnni` = 0x67 (and every ISA above them has one).
pub const DNNL_CPU_ISA_AVX2_VNNI_BIT: c_int = 0x10;
pub const DNNL_CPU_ISA_AVX512_VNNI_BIT: c_int = 0x40;

#[repr(C)]
pub struct dnnl_version_t {
    pub major: c_int,
    pub minor: c_int,
    pub patch: c_int,
    pub hash: *const c_char,
    pub cpu_runtime: c_uint,
    pub gpu_runtime: c_uint,
}

#[repr(C)]
pub struct dnnl_exec_arg_t {
    pub arg: c_int,
    pub memory: dnnl_memory_t,
}

/// Declares the function table: one field per C function, filled from the library by symbol name.
macro_rules! api {
    ($($name:ident: fn($($arg:ty),*) $(-> $ret:ty)?;)*) => {
        pub struct Api {
            $(pub $name: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
            _lib: libloading::Library,
        }
        impl Api {
            /// # Safety
            /// `lib` must be a oneDNN v3 library, so that each symbol has the declared signature.
            pub unsafe fn new(lib: libloading::Library) -> Result<Self, String> {
                Ok(Self {
                    $($name: *lib
                        .get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>(concat!(stringify!($name), "\0").as_bytes())
                        .map_err(|e| format!("symbol {}: {e}", stringify!($name)))?,)*
                    _lib: lib,
                })
            }
        }
    };
}

api! {
    dnnl_version: fn() -> *const dnnl_version_t;
    dnnl_get_effective_cpu_isa: fn() -> c_int;
    dnnl_engine_create: fn(*mut dnnl_engine_t, c_int, usize) -> dnnl_status_t;
    dnnl_stream_create: fn(*mut dnnl_stream_t, dnnl_engine_t, c_uint) -> dnnl_status_t;
    dnnl_stream_wait: fn(dnnl_stream_t) -> dnnl_status_t;
    dnnl_stream_destroy: fn(dnnl_stream_t) -> dnnl_status_t;
    dnnl_memory_desc_create_with_tag: fn(*mut dnnl_memory_desc_t, c_int, *const dnnl_dim_t, c_int, c_int) -> dnnl_status_t;
    dnnl_memory_desc_create_with_strides: fn(*mut dnnl_memory_desc_t, c_int, *const dnnl_dim_t, c_int, *const dnnl_dim_t) -> dnnl_status_t;
    dnnl_memory_desc_clone: fn(*mut dnnl_memory_desc_t, const_dnnl_memory_desc_t) -> dnnl_status_t;
    dnnl_memory_desc_destroy: fn(dnnl_memory_desc_t) -> dnnl_status_t;
    dnnl_memory_desc_get_size: fn(const_dnnl_memory_desc_t) -> usize;
    dnnl_memory_create: fn(*mut dnnl_memory_t, const_dnnl_memory_desc_t, dnnl_engine_t, *mut c_void) -> dnnl_status_t;
    dnnl_memory_destroy: fn(dnnl_memory_t) -> dnnl_status_t;
    dnnl_matmul_primitive_desc_create: fn(*mut dnnl_primitive_desc_t, dnnl_engine_t, const_dnnl_memory_desc_t, const_dnnl_memory_desc_t, const_dnnl_memory_desc_t, const_dnnl_memory_desc_t, dnnl_primitive_attr_t) -> dnnl_status_t;
    dnnl_reorder_primitive_desc_create: fn(*mut dnnl_primitive_desc_t, const_dnnl_memory_desc_t, dnnl_engine_t, const_dnnl_memory_desc_t, dnnl_engine_t, dnnl_primitive_attr_t) -> dnnl_status_t;
    dnnl_primitive_desc_query_md: fn(dnnl_primitive_desc_t, c_int, c_int) -> const_dnnl_memory_desc_t;
    dnnl_primitive_desc_query: fn(dnnl_primitive_desc_t, c_int, c_int, *mut c_void) -> dnnl_status_t;
    dnnl_primitive_desc_destroy: fn(dnnl_primitive_desc_t) -> dnnl_status_t;
    dnnl_primitive_create: fn(*mut dnnl_primitive_t, dnnl_primitive_desc_t) -> dnnl_status_t;
    dnnl_primitive_destroy: fn(dnnl_primitive_t) -> dnnl_status_t;
    dnnl_primitive_execute: fn(dnnl_primitive_t, dnnl_stream_t, c_int, *const dnnl_exec_arg_t) -> dnnl_status_t;
    dnnl_primitive_attr_create: fn(*mut dnnl_primitive_attr_t) -> dnnl_status_t;
    dnnl_primitive_attr_destroy: fn(dnnl_primitive_attr_t) -> dnnl_status_t;
    dnnl_primitive_attr_set_post_ops: fn(dnnl_primitive_attr_t, dnnl_post_ops_t) -> dnnl_status_t;
    dnnl_primitive_attr_set_scratchpad_mode: fn(dnnl_primitive_attr_t, c_int) -> dnnl_status_t;
    dnnl_post_ops_create: fn(*mut dnnl_post_ops_t) -> dnnl_status_t;
    dnnl_post_ops_destroy: fn(dnnl_post_ops_t) -> dnnl_status_t;
    dnnl_post_ops_append_eltwise: fn(dnnl_post_ops_t, c_int, f32, f32) -> dnnl_status_t;
    dnnl_post_ops_append_binary: fn(dnnl_post_ops_t, c_int, const_dnnl_memory_desc_t) -> dnnl_status_t;
    dnnl_post_ops_append_sum: fn(dnnl_post_ops_t, f32, i32, c_int) -> dnnl_status_t;
    dnnl_primitive_attr_set_scales_mask: fn(dnnl_primitive_attr_t, c_int, c_int) -> dnnl_status_t;
}

/// oneDNN's name for a status code (`dnnl_status_t`).
pub fn status_name(s: dnnl_status_t) -> &'static str {
    match s {
        0 => "success",
        1 => "out_of_memory",
        2 => "invalid_arguments",
        3 => "unimplemented",
        5 => "runtime_error",
        6 => "not_required",
        _ => "other error",
    }
}
