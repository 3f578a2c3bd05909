#!/usr/bin/python3
"""The smplx-npz export held to the contract of the tools that read it (issue #15).

Usage: smplx_npz_contract.py contract|smplx|amass LODGE MOTION REST_JOINTS OUTDIR

contract: `lodge export --format smplx-npz` (y-up and --up z), read with numpy alone:
  - the smplx keys: transl (T,3), global_orient (T,3), body_pose (T,63) float32, betas (1,10)
    float32 (broadcast to the batch, as SMPLX.forward expands it), gender 'neutral',
    surface_model_type 'smplx', mocap_framerate 30.0;
  - the AMASS keys: poses (T,165) = global_orient | body_pose | zeros, trans (T,3) = transl,
    mocap_frame_rate 30.0;
  - --up z is the y-up body turned by Rx(+90 deg) about the origin: J0 + transl_z =
    Rx (J0 + transl_y) and R(global_orient_z) = Rx R(global_orient_y); body_pose unchanged.
smplx: where the `smplx` package (and torch) can be imported, builds a stand-in SMPL-X model
  file (SMPLX_NEUTRAL.npz with the arrays and shapes of the released v1.1 file, rest joints =
  REST_JOINTS, all-zero shape, expression and pose blend shapes; no SMPL-X data is needed),
  calls
      smplx.create(path, model_type='smplx', num_betas=10, batch_size=T)(**arrays)
  on the file's own float arrays, and compares the body joints with `lodge export --format
  joints` (our FK); the same call with the rest pose must miss them (the comparison can fail).
  Exits 77 (CTest SKIP_RETURN_CODE) where smplx is not importable: it is not packaged in
  Debian. To run it on Debian 12: `apt-get install python3-torch` and the smplx sources
  (pure Python; github.com/vchoutas/smplx) on PYTHONPATH:
      PYTHONPATH=/path/to/smplx-src ctest --test-dir build -R motion.smplx_npz
  (run so with smplx 0.1.28 at commit 1265df7 and Debian's python3-torch 1.13.1: 1.2e-07 m).
amass: the same with AMASS's body model loader, human_body_prior's BodyModel (AMASS's
  tutorials use it; github.com/nghorbani/human_body_prior, pure Python on torch), on the
  `--up z` file's AMASS keys (poses split as SMPL-X AMASS files are: root 3 | body 63 | jaw 3 |
  eyes 6 | hands 90) and its (1, 10) betas as they are; the joints against our FK turned by
  Rx(+90 deg). Exits 77 where human_body_prior is not importable (not in Debian either). Run
  so with its commit 78c86ea: 4.8e-07 m. Note: AMASS's tutorial repeats `betas[:num_betas]
  [np.newaxis]` over the frames, which assumes AMASS's 1-D (16,) betas; on our (1, 10) it
  gives (T, 1, 10), so pass the file's betas as they are (the model broadcasts them).
"""
import importlib.util
import os
import subprocess
import sys

import numpy as np

SKIP = 77
SMPLX_KEYS = {"transl", "global_orient", "body_pose", "betas", "gender", "surface_model_type",
              "mocap_framerate"}
AMASS_KEYS = {"poses", "trans", "mocap_frame_rate"}
RX = np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0]], dtype=np.float64)  # Rx(+90): y -> z


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def check(cond, msg):
    if not cond:
        fail(msg)


def export(lodge, motion, rest, out, fmt, *extra):
    cmd = [lodge, "export", motion, "--format", fmt, "--skeleton", rest, "-o", out, *extra]
    r = subprocess.run(cmd, capture_output=True, text=True)
    check(r.returncode == 0, " ".join(cmd) + " exited %d: %s" % (r.returncode, r.stderr))
    print("$ " + " ".join(cmd))


def rodrigues(aa):
    """(N,3) axis-angle -> (N,3,3) rotation matrices, float64."""
    aa = np.asarray(aa, dtype=np.float64)
    angle = np.linalg.norm(aa, axis=1, keepdims=True)
    axis = np.where(angle > 1e-12, aa / np.maximum(angle, 1e-300), 0.0)
    x, y, z = axis[:, 0], axis[:, 1], axis[:, 2]
    K = np.zeros((len(aa), 3, 3))
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 0] = -z, y, z
    K[:, 1, 2], K[:, 2, 0], K[:, 2, 1] = -x, -y, x
    s = np.sin(angle)[:, :, None]
    c = np.cos(angle)[:, :, None]
    return np.eye(3)[None] + s * K + (1 - c) * (K @ K)


def contract(lodge, motion, rest, outdir):
    y_path, z_path = os.path.join(outdir, "dance_y.npz"), os.path.join(outdir, "dance_z.npz")
    export(lodge, motion, rest, y_path, "smplx-npz")
    export(lodge, motion, rest, z_path, "smplx-npz", "--up", "z")
    y = np.load(y_path, allow_pickle=False)
    z = np.load(z_path, allow_pickle=False)
    check(set(y.files) == SMPLX_KEYS | AMASS_KEYS, "keys %s" % sorted(y.files))
    T = y["transl"].shape[0]
    check(T > 0, "no frames")
    want = {"transl": ((T, 3), "<f4"), "global_orient": ((T, 3), "<f4"),
            "body_pose": ((T, 63), "<f4"), "betas": ((1, 10), "<f4"),
            "gender": ((), "<U7"), "surface_model_type": ((), "<U5"),
            "mocap_framerate": ((), "<f8"), "poses": ((T, 165), "<f4"), "trans": ((T, 3), "<f4"),
            "mocap_frame_rate": ((), "<f8")}
    for f in (y, z):
        for k, (shape, dtype) in want.items():
            check(f[k].shape == shape and f[k].dtype.str == dtype,
                  "%s: %s %s, expected %s %s" % (k, f[k].shape, f[k].dtype.str, shape, dtype))
    check(str(y["gender"]) == "neutral", "gender %r" % str(y["gender"]))
    check(str(y["surface_model_type"]) == "smplx", "surface_model_type %r" % str(y["surface_model_type"]))
    check(float(y["mocap_framerate"]) == 30.0 and float(y["mocap_frame_rate"]) == 30.0, "frame rate")
    # SMPLX.forward: betas of batch 1 are expanded to the batch of the poses.
    check(np.broadcast_to(y["betas"], (T, 10)).shape == (T, 10) and not y["betas"].any(), "betas")
    check(np.array_equal(y["poses"][:, :3], y["global_orient"]), "poses[:, :3] != global_orient")
    check(np.array_equal(y["poses"][:, 3:66], y["body_pose"]), "poses[:, 3:66] != body_pose")
    check(not y["poses"][:, 66:].any(), "poses[:, 66:] (jaw, eyes, hands) not zero")
    check(np.array_equal(y["trans"], y["transl"]), "trans != transl")
    check(np.abs(y["body_pose"]).sum() > 1.0, "body_pose is all (near) zero")
    # z-up: the whole body turned by Rx about the origin (SMPL-X rotates about J0).
    j0 = np.load(rest).astype(np.float64)[0]
    err_t = np.abs((j0 + z["transl"]) - (j0 + y["transl"].astype(np.float64)) @ RX.T).max()
    err_r = np.abs(rodrigues(z["global_orient"]) - RX[None] @ rodrigues(y["global_orient"])).max()
    check(err_t < 1e-6, "z-up translation off by %.3g m" % err_t)
    check(err_r < 1e-5, "z-up root rotation off by %.3g" % err_r)
    check(np.array_equal(z["body_pose"], y["body_pose"]), "z-up changed body_pose")
    check(np.array_equal(z["trans"], z["transl"]), "z-up trans != transl")
    print("contract: %d frames; keys, shapes, dtypes, betas (1,10) broadcast, AMASS keys OK; "
          "z-up translation err %.2g m, rotation err %.2g" % (T, err_t, err_r))


def standin_model(path, rest_joints):
    """A SMPL-X model file with the real array shapes whose joint regressor returns
    rest_joints exactly: vertex j of the template sits at joint j, J_regressor picks it."""
    V, J = 10475, 55  # SMPL-X: vertices, joints (the vertex count the extra joints index into)
    parents = np.array([-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19,
                        15, 15, 15], dtype=np.int64)  # 22 body joints, then jaw and eyes
    # Hands: 5 fingers x 3 joints each, a chain from the wrist (20 left, 21 right).
    for wrist, start in ((20, 25), (21, 40)):
        for finger in range(5):
            base = start + 3 * finger
            parents = np.append(parents, [wrist, base, base + 1])
    assert len(parents) == J, len(parents)
    v_template = np.zeros((V, 3))
    v_template[:J] = rest_joints[:J]
    J_regressor = np.zeros((J, V))
    J_regressor[np.arange(J), np.arange(J)] = 1.0
    weights = np.zeros((V, J))
    weights[np.arange(J), np.arange(J)] = 1.0
    weights[J:, 0] = 1.0
    kintree = np.stack([parents, np.arange(J)]).astype(np.int64)
    kintree[0, 0] = 2 ** 32 - 1  # as the released files store "no parent"
    # shapedirs: 300 shape + 100 expression directions (SMPLX.SHAPE_SPACE_DIM and
    # EXPRESSION_SPACE_DIM: fewer makes smplx warn and cut num_betas). Zeros compress to nothing.
    np.savez_compressed(
             path, v_template=v_template, f=np.array([[0, 1, 2]] * 8, dtype=np.int64),
             J_regressor=J_regressor, weights=weights, kintree_table=kintree,
             shapedirs=np.zeros((V, 3, 400), dtype=np.float32),
             posedirs=np.zeros((V, 3, (J - 1) * 9), dtype=np.float32),
             hands_componentsl=np.eye(45), hands_componentsr=np.eye(45),
             hands_meanl=np.zeros(45), hands_meanr=np.zeros(45),
             lmk_faces_idx=np.zeros(51, dtype=np.int64), lmk_bary_coords=np.full((51, 3), 1 / 3),
             dynamic_lmk_faces_idx=np.zeros((79, 17), dtype=np.int64),
             dynamic_lmk_bary_coords=np.full((79, 17, 3), 1 / 3))


def importable(name):
    """Whether `name` can be imported, asked before importing torch (seconds) for nothing."""
    if importlib.util.find_spec(name) is None:
        raise ImportError("No module named %r" % name)


def call_smplx(lodge, motion, rest, outdir):
    try:
        importable("smplx")
        import smplx  # noqa: F401
        import torch
    except ImportError as e:
        print("SKIPPED: smplx.create(...)(**arrays) was not called: the smplx package is not "
              "importable here (%s). It is not packaged in Debian, so CI cannot install it "
              "(to run it: apt-get install python3-torch, and the smplx sources on PYTHONPATH). "
              "The file's contract for that call (keys, shapes, dtypes, the (1, 10) betas "
              "broadcast) is checked with numpy alone by motion.smplx_npz.contract." % e)
        return SKIP
    npz, joints = os.path.join(outdir, "dance.npz"), os.path.join(outdir, "dance_joints.npy")
    export(lodge, motion, rest, npz, "smplx-npz")
    export(lodge, motion, rest, joints, "joints")
    rest_joints = np.load(rest).astype(np.float64)
    if rest_joints.shape[0] < 55:
        print("SKIPPED: the stand-in model needs (55, 3) rest joints, got %s" % (rest_joints.shape,))
        return SKIP
    model_path = os.path.join(outdir, "SMPLX_NEUTRAL.npz")
    standin_model(model_path, rest_joints)
    data = np.load(npz)
    T = data["transl"].shape[0]
    # The call of the README recipe: the file's own float arrays, no reshaping.
    arrays = {k: torch.from_numpy(data[k]) for k in ("betas", "global_orient", "body_pose", "transl")}
    print(">>> model = smplx.create(%r, model_type='smplx', num_betas=10, batch_size=%d)"
          % (model_path, T))
    print(">>> model(**{%s})" % ", ".join("%r: %s %s" % (k, tuple(v.shape), v.dtype)
                                          for k, v in arrays.items()))
    model = smplx.create(model_path, model_type="smplx", num_betas=10, batch_size=T)
    out = model(**arrays)
    got = out.joints[:, :22].detach().numpy().astype(np.float64)
    ours = np.load(joints).astype(np.float64)
    check(got.shape == ours.shape, "joints %s vs ours %s" % (got.shape, ours.shape))
    err = np.abs(got - ours).max()
    # The control: the same call in the rest pose must not match (else the check is void).
    rest_pose = dict(arrays, body_pose=torch.zeros_like(arrays["body_pose"]))
    miss = np.abs(model(**rest_pose).joints[:, :22].detach().numpy() - ours).max()
    print("smplx from %s (torch %s): %d frames, max |smplx joints - lodge FK| = %.3g m "
          "(rest-pose control: %.3g m)"
          % (os.path.dirname(smplx.__file__), torch.__version__, T, err, miss))
    check(err < 1e-5, "smplx joints differ from our FK by %.3g m" % err)
    check(miss > 1e-2, "the rest pose matches our FK within %.3g m: the check is void" % miss)
    return 0


def call_amass(lodge, motion, rest, outdir):
    try:
        importable("human_body_prior")
        import torch
        from human_body_prior.body_model.body_model import BodyModel
    except ImportError as e:
        print("SKIPPED: human_body_prior's BodyModel (AMASS's loader) was not called: it is not "
              "importable here (%s); it is not packaged in Debian (to run it: apt-get install "
              "python3-torch, and the human_body_prior sources on PYTHONPATH). The AMASS keys "
              "are checked with numpy alone by motion.smplx_npz.contract." % e)
        return SKIP
    npz, joints = os.path.join(outdir, "dance_z.npz"), os.path.join(outdir, "dance_joints.npy")
    export(lodge, motion, rest, npz, "smplx-npz", "--up", "z")
    export(lodge, motion, rest, joints, "joints")
    model_path = os.path.join(outdir, "model.npz")
    standin_model(model_path, np.load(rest).astype(np.float64))
    d = np.load(npz)
    p = torch.Tensor(d["poses"])
    bm = BodyModel(bm_fname=model_path, num_betas=10)
    check(bm.model_type == "smplx", "BodyModel read the stand-in as %s" % bm.model_type)
    out = bm(root_orient=p[:, :3], pose_body=p[:, 3:66], pose_jaw=p[:, 66:69],
             pose_eye=p[:, 69:75], pose_hand=p[:, 75:], trans=torch.Tensor(d["trans"]),
             betas=torch.Tensor(d["betas"]))
    got = out.Jtr[:, :22].detach().numpy().astype(np.float64)
    ours = np.load(joints).astype(np.float64) @ RX.T  # our y-up FK, turned z-up
    check(got.shape == ours.shape, "joints %s vs ours %s" % (got.shape, ours.shape))
    err = np.abs(got - ours).max()
    y_up = np.abs(got - np.load(joints)).max()  # the control: the y-up joints must miss
    print("human_body_prior BodyModel (torch %s): %d frames at %.0f fps, max |AMASS joints - "
          "lodge FK (z-up)| = %.3g m (y-up control: %.3g m)"
          % (torch.__version__, len(d["trans"]), float(d["mocap_frame_rate"]), err, y_up))
    check(err < 1e-5, "AMASS joints differ from our FK by %.3g m" % err)
    check(y_up > 1e-2, "the z-up joints match the y-up ones within %.3g m" % y_up)
    return 0


def main():
    if len(sys.argv) != 6 or sys.argv[1] not in ("contract", "smplx", "amass"):
        print(__doc__)
        return 2
    mode, lodge, motion, rest, outdir = sys.argv[1:]
    os.makedirs(outdir, exist_ok=True)
    if mode == "contract":
        contract(lodge, motion, rest, outdir)
        return 0
    return (call_smplx if mode == "smplx" else call_amass)(lodge, motion, rest, outdir)


if __name__ == "__main__":
    sys.exit(main())
