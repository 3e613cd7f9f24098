//! libtorch is linked, loads and trains.

#[test]
fn libtorch_tensor_op_and_optimiser_step() {
    let r = bbsea::policy::backend_check(100).expect("libtorch works");
    assert!(r.loss_before > 0.1, "the untrained layer is off: {}", r.loss_before);
    assert!(r.loss_after < r.loss_before * 0.01, "AdamW steps reduce the loss: {} -> {}", r.loss_before, r.loss_after);
}
