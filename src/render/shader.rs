//! GLSL programs, embedded in the binary and compiled with errors that name their file.

use std::ffi::CString;

use gl::types::{GLenum, GLint, GLuint};

use super::RenderError;

/// A shader source embedded at build time, with the file name used in error messages.
#[derive(Debug, Clone, Copy)]
pub struct Source {
    pub file: &'static str,
    pub text: &'static str,
}

#[macro_export]
macro_rules! shader_source {
    ($file:literal) => {
        $crate::render::shader::Source {
            file: concat!("shaders/", $file),
            text: include_str!(concat!("../../shaders/", $file)),
        }
    };
    // A shader that uses a library: the library (which starts with `#version`) goes first, and
    // `#line 1` makes the driver's messages count the shader's own lines.
    ($file:literal, $library:literal) => {
        $crate::render::shader::Source {
            file: concat!("shaders/", $file),
            text: concat!(
                include_str!(concat!("../../shaders/", $library)),
                "\n#line 1\n",
                include_str!(concat!("../../shaders/", $file))
            ),
        }
    };
}

pub struct Program {
    pub id: GLuint,
}

impl Program {
    pub fn new(vertex: Source, fragment: Source) -> Result<Program, RenderError> {
        Program::with_attributes(vertex, fragment, &[])
    }

    /// A program whose vertex attributes `attributes[i]` sit in slot `i`, so programs sharing a
    /// vertex shader can share one vertex array (GLSL 1.40 has no `layout(location)`).
    pub fn with_attributes(
        vertex: Source,
        fragment: Source,
        attributes: &[&str],
    ) -> Result<Program, RenderError> {
        Program::build(vertex, fragment, attributes, "")
    }

    /// A program whose fragment shader is compiled with `prelude` (`#define` lines) after its
    /// `#version`: values fixed for a whole render baked in as constants, which llvmpipe then
    /// folds instead of loading a uniform for every pixel (see `surface`).
    pub fn specialised(
        vertex: Source,
        fragment: Source,
        prelude: &str,
    ) -> Result<Program, RenderError> {
        Program::build(vertex, fragment, &[], prelude)
    }

    fn build(
        vertex: Source,
        fragment: Source,
        attributes: &[&str],
        prelude: &str,
    ) -> Result<Program, RenderError> {
        unsafe {
            let vs = compile(gl::VERTEX_SHADER, vertex, "")?;
            let fs = match compile(gl::FRAGMENT_SHADER, fragment, prelude) {
                Ok(fs) => fs,
                Err(e) => {
                    gl::DeleteShader(vs);
                    return Err(e);
                }
            };
            let id = gl::CreateProgram();
            gl::AttachShader(id, vs);
            gl::AttachShader(id, fs);
            for (slot, name) in attributes.iter().enumerate() {
                let c = CString::new(*name).expect("attribute names have no NUL");
                gl::BindAttribLocation(id, slot as GLuint, c.as_ptr());
            }
            gl::LinkProgram(id);
            gl::DeleteShader(vs);
            gl::DeleteShader(fs);
            let mut ok = 0;
            gl::GetProgramiv(id, gl::LINK_STATUS, &mut ok);
            if ok == 0 {
                let log = info_log(id, gl::GetProgramiv, gl::GetProgramInfoLog);
                gl::DeleteProgram(id);
                return Err(RenderError::Shader {
                    file: format!("{} + {}", vertex.file, fragment.file),
                    stage: "link",
                    log,
                });
            }
            Ok(Program { id })
        }
    }

    /// Location of a uniform the program must have (a missing one is a shader/code mismatch).
    pub fn uniform(&self, name: &str) -> Result<GLint, RenderError> {
        let c = CString::new(name).expect("uniform names have no NUL");
        let loc = unsafe { gl::GetUniformLocation(self.id, c.as_ptr()) };
        if loc < 0 {
            return Err(RenderError::Gl(format!(
                "uniform `{name}` not found in program"
            )));
        }
        Ok(loc)
    }

    pub fn attribute(&self, name: &str) -> Result<GLuint, RenderError> {
        let c = CString::new(name).expect("attribute names have no NUL");
        let loc = unsafe { gl::GetAttribLocation(self.id, c.as_ptr()) };
        if loc < 0 {
            return Err(RenderError::Gl(format!(
                "attribute `{name}` not found in program"
            )));
        }
        Ok(loc as GLuint)
    }
}

impl Drop for Program {
    fn drop(&mut self) {
        unsafe { gl::DeleteProgram(self.id) };
    }
}

/// `text` with `prelude` after its first line (`#version`, which must come first), and a
/// `#line` so the driver's messages count the file's lines as before.
fn with_prelude(text: &str, prelude: &str) -> String {
    if prelude.is_empty() {
        return text.to_string();
    }
    let (version, rest) = text.split_once('\n').unwrap_or((text, ""));
    format!("{version}\n{prelude}#line 2\n{rest}")
}

unsafe fn compile(kind: GLenum, src: Source, prelude: &str) -> Result<GLuint, RenderError> {
    unsafe {
        let id = gl::CreateShader(kind);
        let text =
            CString::new(with_prelude(src.text, prelude)).map_err(|_| RenderError::Shader {
                file: src.file.to_string(),
                stage: "compile",
                log: "source contains a NUL byte".into(),
            })?;
        gl::ShaderSource(id, 1, &text.as_ptr(), std::ptr::null());
        gl::CompileShader(id);
        let mut ok = 0;
        gl::GetShaderiv(id, gl::COMPILE_STATUS, &mut ok);
        if ok == 0 {
            let log = info_log(id, gl::GetShaderiv, gl::GetShaderInfoLog);
            gl::DeleteShader(id);
            return Err(RenderError::Shader {
                file: src.file.to_string(),
                stage: "compile",
                log,
            });
        }
        Ok(id)
    }
}

type GetIv = unsafe fn(GLuint, GLenum, *mut GLint);
type GetLog =
    unsafe fn(GLuint, gl::types::GLsizei, *mut gl::types::GLsizei, *mut gl::types::GLchar);

unsafe fn info_log(id: GLuint, get_iv: GetIv, get_log: GetLog) -> String {
    unsafe {
        let mut len = 0;
        get_iv(id, gl::INFO_LOG_LENGTH, &mut len);
        let mut buf = vec![0u8; len.max(1) as usize];
        let mut written = 0;
        get_log(
            id,
            buf.len() as i32,
            &mut written,
            buf.as_mut_ptr() as *mut _,
        );
        buf.truncate(written.max(0) as usize);
        String::from_utf8_lossy(&buf).trim_end().to_string()
    }
}
