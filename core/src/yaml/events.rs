/*!
libyaml's event parser (the C library PyYAML and rcl read YAML with, as Rust in
`unsafe-libyaml`): the one place this crate calls unsafe code. It takes what those readers take
(cuRobo's files indent flow mappings as no YAML 1.2 parser would) and says faults in its own
fixed words and places, which never hold the text.
*/

use std::ffi::CStr;

use unsafe_libyaml as unsafe_sys;

use super::Mark;

/// One event, owned.
pub(super) enum Event {
    /// A document, a stream, or their ends: nothing to build.
    Frame,
    /// Another document starts.
    DocumentStart,
    /// A collection opens: a mapping or a sequence, its anchor, whether it has a tag.
    Open {
        /// A mapping (else a sequence).
        mapping: bool,
        /// Its anchor.
        anchor: Option<Vec<u8>>,
        /// Written with a tag.
        tagged: bool,
    },
    /// The innermost collection closes.
    Close,
    /// A scalar: its text, whether plain, its anchor, whether it has a tag.
    Scalar {
        /// Its text.
        text: String,
        /// Written without quotes or block style.
        plain: bool,
        /// Its anchor.
        anchor: Option<Vec<u8>>,
        /// Written with a tag.
        tagged: bool,
    },
    /// An alias of an anchor.
    Alias(Vec<u8>),
    /// The end of the stream.
    End,
}

/// A parser over one text (held for as long as the parser reads it).
pub(super) struct Events<'a> {
    parser: Box<unsafe_sys::yaml_parser_t>,
    _text: &'a str,
}

impl<'a> Events<'a> {
    /// A parser of `text`.
    pub(super) fn new(text: &'a str) -> Self {
        // SAFETY: the parser is boxed (its address stays put), initialised before use, and
        // reads `text`, which outlives it (`_text`).
        unsafe {
            let mut parser = Box::new(std::mem::MaybeUninit::<unsafe_sys::yaml_parser_t>::zeroed().assume_init());
            let p: *mut unsafe_sys::yaml_parser_t = &mut *parser;
            if unsafe_sys::yaml_parser_initialize(p).fail {
                // Only an allocation failure; the parser then reports it at the first event.
            }
            unsafe_sys::yaml_parser_set_encoding(p, unsafe_sys::YAML_UTF8_ENCODING);
            unsafe_sys::yaml_parser_set_input_string(p, text.as_ptr(), text.len() as u64);
            Self { parser, _text: text }
        }
    }

    /// The next event and where it starts, or libyaml's words for the fault and its place.
    pub(super) fn next(&mut self) -> Result<(Event, Mark), (Mark, String)> {
        let p: *mut unsafe_sys::yaml_parser_t = &mut *self.parser;
        // SAFETY: `p` is initialised; the event is read only after a successful parse, and
        // deleted once copied out.
        unsafe {
            let mut event = std::mem::MaybeUninit::<unsafe_sys::yaml_event_t>::zeroed();
            if self.parser.error != unsafe_sys::YAML_NO_ERROR || unsafe_sys::yaml_parser_parse(p, event.as_mut_ptr()).fail {
                return Err(fault(&self.parser));
            }
            let e = event.assume_init_mut();
            let at = mark(e.start_mark);
            let out = convert(e);
            unsafe_sys::yaml_event_delete(e);
            Ok((out, at))
        }
    }
}

impl Drop for Events<'_> {
    fn drop(&mut self) {
        // SAFETY: initialised in `new`, deleted once.
        unsafe { unsafe_sys::yaml_parser_delete(&mut *self.parser) }
    }
}

fn mark(m: unsafe_sys::yaml_mark_t) -> Mark {
    Mark { line: m.line as usize + 1, column: m.column as usize + 1 }
}

/// libyaml's words for a fault (fixed text of the library: "did not find expected key"), and
/// where.
fn fault(p: &unsafe_sys::yaml_parser_t) -> (Mark, String) {
    let text = |s: *const std::ffi::c_char| {
        // SAFETY: libyaml's problem and context are null or static C strings.
        (!s.is_null()).then(|| unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
    };
    let what = match (text(p.context), text(p.problem)) {
        (Some(c), Some(pr)) => format!("{pr}, {c}"),
        (None, Some(pr)) => pr,
        (Some(c), None) => c,
        (None, None) => "unreadable".into(),
    };
    (mark(p.problem_mark), what)
}

/// A C string of libyaml's (an anchor), copied.
unsafe fn bytes(s: *const u8) -> Option<Vec<u8>> {
    // SAFETY: null or a NUL-terminated string owned by the event.
    (!s.is_null()).then(|| unsafe { CStr::from_ptr(s.cast()) }.to_bytes().to_vec())
}

/// The owned form of a parsed event.
unsafe fn convert(e: &unsafe_sys::yaml_event_t) -> Event {
    // SAFETY: each arm reads the union member its event type fills.
    unsafe {
        match e.type_ {
            unsafe_sys::YAML_DOCUMENT_START_EVENT => Event::DocumentStart,
            unsafe_sys::YAML_STREAM_END_EVENT => Event::End,
            unsafe_sys::YAML_ALIAS_EVENT => Event::Alias(bytes(e.data.alias.anchor).unwrap_or_default()),
            unsafe_sys::YAML_SCALAR_EVENT => {
                let s = e.data.scalar;
                let raw = std::slice::from_raw_parts(s.value, s.length as usize);
                Event::Scalar {
                    text: String::from_utf8_lossy(raw).into_owned(),
                    plain: s.style == unsafe_sys::YAML_PLAIN_SCALAR_STYLE,
                    anchor: bytes(s.anchor),
                    tagged: !s.tag.is_null(),
                }
            }
            unsafe_sys::YAML_SEQUENCE_START_EVENT => {
                let s = e.data.sequence_start;
                Event::Open { mapping: false, anchor: bytes(s.anchor), tagged: !s.tag.is_null() }
            }
            unsafe_sys::YAML_MAPPING_START_EVENT => {
                let s = e.data.mapping_start;
                Event::Open { mapping: true, anchor: bytes(s.anchor), tagged: !s.tag.is_null() }
            }
            unsafe_sys::YAML_SEQUENCE_END_EVENT | unsafe_sys::YAML_MAPPING_END_EVENT => Event::Close,
            _ => Event::Frame,
        }
    }
}
