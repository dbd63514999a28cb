"""Lloyd k-means: ztrs-vocab against scikit-learn on the same corpus, centres and iteration count.

Run through kmeans_vs_sklearn.sh, which builds the corpus and our run with `cargo xtask build-vocab`.
Both start from the same k-means++ centres (ours, written with --init-out), run the same number of
Lloyd iterations (tol = 0) and report the inertia of their final centres and labels.
"""

import json
import sys
import time

import numpy as np
import sklearn
from sklearn.cluster import KMeans
from threadpoolctl import threadpool_info


def main() -> None:
    corpus_npy, init_npy, ours_json, max_iter = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
    x = np.load(corpus_npy).reshape(-1, 120).astype(np.float32)
    init = np.load(init_npy).reshape(-1, 120).astype(np.float32)
    with open(ours_json) as f:
        ours = json.load(f)
    k = init.shape[0]
    km = KMeans(n_clusters=k, init=init, n_init=1, max_iter=max_iter, tol=0.0, algorithm="lloyd")
    started = time.perf_counter()
    km.fit(x)
    seconds = time.perf_counter() - started
    # Inertia in float64 from sklearn's final centres and labels (sklearn's own value is float32-summed).
    d = x.astype(np.float64) - km.cluster_centers_.astype(np.float64)[km.labels_]
    inertia = float((d * d).sum())
    threads = [i.get("num_threads") for i in threadpool_info()]
    print(f"scikit-learn {sklearn.__version__}, numpy {np.__version__}, BLAS/OpenMP threads {threads}")
    print(f"{'':>14} {'k':>6} {'n':>8} {'iters':>6} {'seconds':>9} {'inertia':>14}")
    print(f"{'scikit-learn':>14} {k:>6} {x.shape[0]:>8} {km.n_iter_:>6} {seconds:>9.2f} {inertia:>14.6e}")
    print(
        f"{'ztrs-vocab':>14} {ours['k']:>6} {ours['corpus_train']['windows']:>8} {ours['iterations']:>6} "
        f"{ours['lloyd_seconds']:>9.2f} {ours['inertia']:>14.6e}"
    )
    print(
        f"speed-up {seconds / ours['lloyd_seconds']:.2f}x, "
        f"inertia ours/sklearn - 1 = {100 * (ours['inertia'] / inertia - 1):+.4f} %"
    )


if __name__ == "__main__":
    main()
