"""Pure-PyTorch reference of HIDA's networks (inference cross-check and training).

    from models.reference.ddunet import DDUNet             # HIDA dual-decoder U-Net (S: m=16)
    from models.reference.pointgroup import PointGroup, prepare_scene, prepare_batch
    from models.convert import write_model                  # model -> .safetensors for C++

    net = DDUNet(m=16)                                      # 506 state-dict entries, 4.06 M params
    vin = prepare_scene(xyz_float32_Nx3, rgb_uint8_Nx3)     # PointGroup test-time input path
    out = net(vin)    # semantic_logits [N,20], offsets [N,3], features [N,m] (point order)
    scores = net.score(out["features"], vin.extra["xyz_middle"], [idx_tensor, ...])
    write_model(net.state_dict(), net.hyper_parameters(), "ddunet-s.safetensors")

Training: build batches with prepare_batch([{'xyz_middle': ..., 'rgb': ...}, ...]) after your
own augmentation/crop; everything is differentiable and runs on CUDA as well. The state-dict
names are documented (and frozen) in ddunet.py and pointgroup.py.
"""
