//! One binary, two targets.
//!
//! * `--target thumbv7em-none-eabihf`: bare-metal firmware for a Cortex-M4F
//!   (run under QEMU's `netduinoplus2`, an STM32F405). It renders
//!   [`tempera_embedded::Settings::CI`], writes the report to the host's
//!   standard output over semihosting, and writes its memory measurements
//!   (stack high-water mark from stack painting, static RAM, `size_of`s) to
//!   the host's standard error. No allocator is linked.
//! * the host (std): `tempera-embedded` prints the same report for the same
//!   settings; `tempera-embedded compare A B [--tolerance REL]` compares two
//!   reports; `tempera-embedded pfm REPORT OUT.pfm` turns one into an image;
//!   `tempera-embedded sizes` prints the host's `size_of`s;
//!   `tempera-embedded reference REPORT [SPP]` checks a report's
//!   normalization against the path tracer.

#![cfg_attr(target_os = "none", no_std, no_main)]

#[cfg(target_os = "none")]
mod firmware {
    use core::fmt::Write;

    use cortex_m_rt::entry;
    use cortex_m_semihosting::{debug, hio};
    use panic_semihosting as _;

    use tempera_embedded::{Film, Phase, Settings, render_observed, write_report, write_sizes};

    /// The film lives in .bss, not on the stack.
    static mut FILM: Film = Film::new();

    /// Buffers semihosting output: one host call per line, not per `write!`
    /// fragment.
    struct LineWriter<W: Write> {
        out: W,
        buf: [u8; 256],
        len: usize,
    }

    impl<W: Write> LineWriter<W> {
        fn new(out: W) -> Self {
            LineWriter {
                out,
                buf: [0; 256],
                len: 0,
            }
        }
        fn flush(&mut self) -> core::fmt::Result {
            // Only whole UTF-8 strings are ever copied in, so the buffer is
            // valid UTF-8 up to `len`.
            let s = core::str::from_utf8(&self.buf[..self.len]).map_err(|_| core::fmt::Error)?;
            self.out.write_str(s)?;
            self.len = 0;
            Ok(())
        }
    }

    impl<W: Write> Write for LineWriter<W> {
        fn write_str(&mut self, s: &str) -> core::fmt::Result {
            if self.len + s.len() > self.buf.len() {
                self.flush()?;
                if s.len() > self.buf.len() {
                    return self.out.write_str(s);
                }
            }
            self.buf[self.len..self.len + s.len()].copy_from_slice(s.as_bytes());
            self.len += s.len();
            if s.ends_with('\n') {
                self.flush()?;
            }
            Ok(())
        }
    }

    unsafe extern "C" {
        static _stack_start: u32;
        static _stack_end: u32;
        static __sbss: u32;
        static __ebss: u32;
        static __sdata: u32;
        static __edata: u32;
    }

    fn addr(p: *const u32) -> usize {
        p as usize
    }

    /// The stack region `[_stack_end, _stack_start)`: cortex-m-rt's
    /// `paint-stack` fills it with `STACK_PAINT_VALUE` before `main`.
    fn stack_region() -> (usize, usize) {
        (addr(&raw const _stack_end), addr(&raw const _stack_start))
    }

    /// Bytes of stack used so far: the lowest word no longer painted is the
    /// high-water mark.
    fn stack_high_water() -> usize {
        let (end, start) = stack_region();
        let mut p = end;
        while p < start {
            // SAFETY: [end, start) is this program's stack region, word
            // aligned (the linker script asserts it), and readable.
            let word = unsafe { core::ptr::read_volatile(p as *const u32) };
            if word != cortex_m_rt::STACK_PAINT_VALUE {
                break;
            }
            p += 4;
        }
        start - p
    }

    /// Paints the free stack below the current stack pointer again, so that
    /// the next high-water mark measures only what runs from here on. Returns
    /// the stack depth here (bytes in use by the callers' frames).
    fn repaint_free_stack() -> usize {
        let (end, start) = stack_region();
        let sp = cortex_m::register::msp::read() as usize & !3;
        let mut p = end;
        while p < sp {
            // SAFETY: below the stack pointer nothing is live (no interrupt
            // is enabled); this function's own frame is above `sp`.
            unsafe { core::ptr::write_volatile(p as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
            p += 4;
        }
        start - sp
    }

    #[entry]
    fn main() -> ! {
        let film: *mut Film = &raw mut FILM;
        // SAFETY: the only reference to FILM, taken once; no interrupts.
        let film = unsafe { &mut *film };
        let settings = Settings::CI;
        let (mut boot_peak, mut boot_depth) = (0, 0);
        let result = render_observed(film, &settings, &mut |phase| {
            if phase == Phase::Bootstrapped {
                boot_peak = stack_high_water();
                boot_depth = repaint_free_stack();
            }
        });
        let mut out = LineWriter::new(hio::hstdout().unwrap_or_else(|_| fail()));
        let ok = match &result {
            Ok(summary) => write_report(&mut out, film, summary).is_ok(),
            Err(_) => false,
        };
        let rest_peak = stack_high_water();
        let (end, start) = stack_region();
        let mut err = LineWriter::new(hio::hstderr().unwrap_or_else(|_| fail()));
        let bss = addr(&raw const __ebss) - addr(&raw const __sbss);
        let data = addr(&raw const __edata) - addr(&raw const __sdata);
        let _ = writeln!(
            err,
            "firmware: thumbv7em-none-eabihf, render {}",
            if ok { "ok" } else { "FAILED" }
        );
        if let Err(e) = &result {
            let _ = writeln!(err, "firmware: {e:?}");
        }
        let _ = writeln!(
            err,
            "firmware: stack peak {} B of a {} B stack region (paint-stack): \
             {boot_peak} B up to the end of bootstrap, {rest_peak} B in the sweeps \
             and the report (the stack is {boot_depth} B deep between them)",
            boot_peak.max(rest_peak),
            start - end
        );
        let _ = writeln!(err, "firmware: static RAM .bss {bss} B + .data {data} B");
        let _ = write_sizes(&mut err);
        debug::exit(if ok {
            debug::EXIT_SUCCESS
        } else {
            debug::EXIT_FAILURE
        });
        fail()
    }

    fn fail() -> ! {
        debug::exit(debug::EXIT_FAILURE);
        loop {
            cortex_m::asm::bkpt();
        }
    }
}

#[cfg(not(target_os = "none"))]
fn main() -> std::process::ExitCode {
    host::main()
}

#[cfg(not(target_os = "none"))]
mod host {
    use std::io::Write as _;
    use std::process::ExitCode;

    use tempera_embedded::{Film, HEIGHT, PIXELS, Settings, WIDTH, render, write_report};

    pub fn main() -> ExitCode {
        let args: Vec<String> = std::env::args().skip(1).collect();
        let result = match args.first().map(String::as_str) {
            None => render_report(),
            Some("compare") => compare(&args[1..]),
            Some("pfm") => pfm(&args[1..]),
            Some("sizes") => sizes(),
            Some("reference") => reference(&args[1..]),
            Some(other) => Err(format!(
                "unknown command {other:?}; usage: tempera-embedded [compare A B [--tolerance REL] | pfm REPORT OUT.pfm | sizes | reference REPORT [SPP]]"
            )),
        };
        match result {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("tempera-embedded: {e}");
                ExitCode::FAILURE
            }
        }
    }

    /// A sanity check of the normalization: the path tracer's image of the
    /// same scene against a report's, by mean and by relative RMS error.
    fn reference(args: &[String]) -> Result<(), String> {
        let (report, spp) = match args {
            [r] => (r, 4096),
            [r, spp] => (r, spp.parse().map_err(|e| format!("SPP: {e}"))?),
            _ => return Err("usage: reference REPORT [SPP]".into()),
        };
        let r = read_report(report)?;
        let scene = tempera_embedded::scene().map_err(|e| format!("camera: {e:?}"))?;
        let tracer =
            tempera_kernel::PathTracer::with_max_segments(tempera_embedded::SEGMENTS as u32);
        let mut sampler = tempera_kernel::PcgSampler::new(1, 0);
        let mut pt = vec![[0.0f32; 3]; PIXELS];
        tracer.render_pixels(&scene, &mut sampler, spp, 0..PIXELS as u32, |i, rgb| {
            pt[i as usize] = rgb.to_array()
        });
        let mean = |p: &[[f32; 3]]| {
            p.iter().flatten().map(|&c| c as f64).sum::<f64>() / (3 * PIXELS) as f64
        };
        let (m_pt, m_r) = (mean(&pt), mean(&r.pixels));
        let sq: f64 = pt
            .iter()
            .flatten()
            .zip(r.pixels.iter().flatten())
            .map(|(&a, &b)| (a as f64 - b as f64).powi(2))
            .sum();
        let rrmse = (sq / (3 * PIXELS) as f64).sqrt() / m_pt;
        println!(
            "reference: path tracer at {spp} spp mean {m_pt:.6}, report mean {m_r:.6} \
             (ratio {:.4}), relative RMS error of the report {rrmse:.3}",
            m_r / m_pt
        );
        Ok(())
    }

    fn sizes() -> Result<(), String> {
        let mut s = String::new();
        tempera_embedded::write_sizes(&mut s).map_err(|e| e.to_string())?;
        print!("{s}");
        Ok(())
    }

    fn render_report() -> Result<(), String> {
        let mut film = Box::new(Film::new());
        let start = std::time::Instant::now();
        let summary = render(&mut film, &Settings::CI).map_err(|e| format!("{e:?}"))?;
        let elapsed = start.elapsed();
        let mut s = String::new();
        write_report(&mut s, &film, &summary).map_err(|e| e.to_string())?;
        std::io::stdout()
            .write_all(s.as_bytes())
            .map_err(|e| e.to_string())?;
        eprintln!("host: rendered in {elapsed:.2?}");
        Ok(())
    }

    /// A parsed report: header lines and the image.
    struct Report {
        header: Vec<String>,
        pixels: Vec<[f32; 3]>,
    }

    fn read_report(path: &str) -> Result<Report, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
        let mut header = Vec::new();
        let mut pixels = Vec::new();
        let mut in_pixels = false;
        let mut ended = false;
        for line in text.lines() {
            if line.starts_with("end ") {
                header.push(line.to_string());
                ended = true;
                break;
            }
            if in_pixels {
                let bits: Result<Vec<u32>, _> = line
                    .split_whitespace()
                    .map(|w| u32::from_str_radix(w, 16))
                    .collect();
                match bits.as_deref() {
                    Ok([r, g, b]) => pixels.push([r, g, b].map(|x| f32::from_bits(*x))),
                    _ => return Err(format!("{path}: bad pixel line {line:?}")),
                }
            } else {
                in_pixels = line.starts_with("pixels ");
                header.push(line.to_string());
            }
        }
        if !ended || pixels.len() != PIXELS {
            return Err(format!(
                "{path}: truncated report ({} of {PIXELS} pixels)",
                pixels.len()
            ));
        }
        Ok(Report { header, pixels })
    }

    /// Exits non-zero unless the reports agree: the same header (M, b and
    /// the acceptance counts, bit for bit) and every channel within the
    /// relative tolerance (default 0: bit-identical).
    fn compare(args: &[String]) -> Result<(), String> {
        let (a, b, tol) = match args {
            [a, b] => (a, b, 0.0),
            [a, b, flag, t] if flag == "--tolerance" => (
                a,
                b,
                t.parse::<f64>().map_err(|e| format!("--tolerance: {e}"))?,
            ),
            _ => return Err("usage: compare A B [--tolerance REL]".into()),
        };
        let (ra, rb) = (read_report(a)?, read_report(b)?);
        let mut identical = 0usize;
        let mut max_rel = 0.0f64;
        let mut max_abs = 0.0f64;
        let mut worst = 0usize;
        for (i, (pa, pb)) in ra.pixels.iter().zip(&rb.pixels).enumerate() {
            if pa.map(f32::to_bits) == pb.map(f32::to_bits) {
                identical += 1;
            }
            for c in 0..3 {
                let (x, y) = (pa[c] as f64, pb[c] as f64);
                let abs = (x - y).abs();
                let rel = if abs == 0.0 {
                    0.0
                } else {
                    abs / x.abs().max(y.abs())
                };
                let rel = if rel.is_nan() { f64::INFINITY } else { rel };
                if rel > max_rel {
                    max_rel = rel;
                    worst = i;
                }
                max_abs = max_abs.max(abs);
            }
        }
        let header_diffs: Vec<(&String, &String)> = ra
            .header
            .iter()
            .zip(&rb.header)
            .filter(|(x, y)| x != y)
            .collect();
        let mean = |r: &Report| {
            r.pixels.iter().flatten().map(|&c| c as f64).sum::<f64>() / (3 * PIXELS) as f64
        };
        println!(
            "compare: {identical}/{PIXELS} pixels bit-identical, max |Δ| {max_abs:.3e}, \
             max relative Δ {max_rel:.3e} (pixel {worst}), mean {:.6} vs {:.6}, \
             {} header lines differ",
            mean(&ra),
            mean(&rb),
            header_diffs.len()
        );
        for (x, y) in &header_diffs {
            println!("  {a}: {x}\n  {b}: {y}");
        }
        if ra.header.len() != rb.header.len() {
            return Err("the reports have different headers".into());
        }
        if tol == 0.0 && (identical != PIXELS || !header_diffs.is_empty()) {
            return Err("the reports are not bit-identical".into());
        }
        if max_rel > tol {
            return Err(format!(
                "max relative difference {max_rel:.3e} exceeds the tolerance {tol:.3e}"
            ));
        }
        Ok(())
    }

    /// Little-endian PFM ("PF", bottom row first).
    fn pfm(args: &[String]) -> Result<(), String> {
        let [input, output] = args else {
            return Err("usage: pfm REPORT OUT.pfm".into());
        };
        let r = read_report(input)?;
        let mut bytes = format!("PF\n{WIDTH} {HEIGHT}\n-1.0\n").into_bytes();
        for row in (0..HEIGHT as usize).rev() {
            for px in &r.pixels[row * WIDTH as usize..(row + 1) * WIDTH as usize] {
                for c in px {
                    bytes.extend_from_slice(&c.to_le_bytes());
                }
            }
        }
        std::fs::write(output, bytes).map_err(|e| format!("{output}: {e}"))
    }
}
