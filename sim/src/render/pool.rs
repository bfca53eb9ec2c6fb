//! Renderers shared by the trials that run at once.
//!
//! Where it sits in the data flow: the runner keeps one [`RenderPool`] for a whole evaluation;
//! each trial takes a renderer from it for its episode and gives it back when done, so a
//! device, its compiled pipeline and the uploaded meshes are made once per worker thread rather
//! than once per trial. Which renderer a trial gets changes nothing in its frames: every
//! renderer of the same options draws the same state to the same bytes.

use std::ops::Deref;
use std::sync::Mutex;

use super::gpu::Renderer;
use super::options::{RenderError, RenderOptions};
use crate::assets::SimAssets;
use crate::world::World;

/// Idle renderers, reused by later trials.
#[derive(Default)]
pub struct RenderPool {
    idle: Mutex<Vec<Renderer>>,
}

impl std::fmt::Debug for RenderPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let idle = self.idle.lock().map(|v| v.len()).unwrap_or(0);
        f.debug_struct("RenderPool").field("idle", &idle).finish()
    }
}

/// A renderer taken from a pool; it goes back to the pool when dropped.
pub struct Pooled<'a> {
    pool: &'a RenderPool,
    renderer: Option<Renderer>,
}

impl RenderPool {
    /// An empty pool.
    pub fn new() -> Self {
        Self::default()
    }

    /// A renderer with `options` that has `world`'s meshes: an idle one if there is one (its
    /// missing meshes uploaded), else a new device.
    pub fn take(
        &self,
        assets: &SimAssets,
        world: &World,
        options: &RenderOptions,
    ) -> Result<Pooled<'_>, RenderError> {
        let idle = {
            let mut idle = self
                .idle
                .lock()
                .map_err(|_| RenderError::Readback("render pool poisoned".into()))?;
            idle.iter()
                .position(|r| r.options() == options)
                .map(|k| idle.swap_remove(k))
        };
        let renderer = match idle {
            Some(mut r) => {
                r.prepare(assets, world)?;
                r
            }
            None => Renderer::new(assets, world, options.clone())?,
        };
        Ok(Pooled {
            pool: self,
            renderer: Some(renderer),
        })
    }

    /// Renderers waiting to be reused.
    pub fn idle(&self) -> usize {
        self.idle.lock().map(|v| v.len()).unwrap_or(0)
    }
}

impl Deref for Pooled<'_> {
    type Target = Renderer;
    fn deref(&self) -> &Renderer {
        self.renderer
            .as_ref()
            .expect("a pooled renderer is present until dropped")
    }
}

impl Drop for Pooled<'_> {
    fn drop(&mut self) {
        if let (Some(r), Ok(mut idle)) = (self.renderer.take(), self.pool.idle.lock()) {
            idle.push(r);
        }
    }
}
