/*
 * Optional C kernels for sdsrm: Gaussian mixture regression with its Jacobian, and the damped
 * Gauss-Newton inverse of SDSRM, point by point.
 *
 * They are accelerators of the numpy reference code, sdsrm/gmr.py (GMR._terms and
 * GMR.predict_with_jacobian) and sdsrm/model.py (SDSRM._newton), and follow it line by line,
 * so the results agree to round-off (tests/core/test_native.py). numpy spends ~1 us per call
 * on tiny arrays, and one velocity evaluation needs a few dozen such calls; here it is one call.
 *
 * The mixture is passed as one packed float64 buffer (see sdsrm/gmr.py, GMR._pack):
 *   log_weights (K) | mu_in (K, di) | precisions (K, di, di) | gains (K, do, di) | offsets (K, do)
 * All arrays are C-contiguous float64; the Python wrappers guarantee it and this file checks
 * the byte sizes.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    Py_ssize_t K, di, dout;
    double nu; /* degrees of freedom of t gates; 0: Gaussian gates */
    const double *log_w, *mu, *prec, *gain, *off;
    /* workspace: log_h/h (K), pd (K*di), yk (K*do), mean_pd (di) */
    double *h, *pd, *yk, *mean_pd;
} Mixture;

static int mixture_init(Mixture *m, const double *packed, Py_ssize_t n_packed, Py_ssize_t K, Py_ssize_t di,
                        Py_ssize_t dout, double nu) {
    if (K < 1 || di < 1 || dout < 1) {
        PyErr_SetString(PyExc_ValueError, "K, d_in and d_out must be positive");
        return -1;
    }
    if (!(nu >= 0.0) || isinf(nu)) {
        PyErr_SetString(PyExc_ValueError, "nu must be 0 (Gaussian gates) or a positive finite number");
        return -1;
    }
    m->nu = nu;
    Py_ssize_t need = K * (1 + di + di * di + dout * di + dout);
    if (n_packed != need) {
        PyErr_Format(PyExc_ValueError, "packed mixture has %zd values; expected %zd for K=%zd, d_in=%zd, d_out=%zd",
                     n_packed, need, K, di, dout);
        return -1;
    }
    m->K = K;
    m->di = di;
    m->dout = dout;
    m->log_w = packed;
    m->mu = m->log_w + K;
    m->prec = m->mu + K * di;
    m->gain = m->prec + K * di * di;
    m->off = m->gain + K * dout * di;
    m->h = (double *)malloc(sizeof(double) * (size_t)(K + K * di + K * dout + di));
    if (m->h == NULL) {
        PyErr_NoMemory();
        return -1;
    }
    m->pd = m->h + K;
    m->yk = m->pd + K * di;
    m->mean_pd = m->yk + K * dout;
    return 0;
}

static void mixture_free(Mixture *m) { free(m->h); }

/* y(x) (do) and, if jac != NULL, dy/dx (do, di), as GMR.predict_with_jacobian. */
static void gmr_point(Mixture *m, const double *x, double *y, double *jac) {
    const Py_ssize_t K = m->K, di = m->di, dout = m->dout;
    double max_log = -HUGE_VAL;
    for (Py_ssize_t k = 0; k < K; k++) {
        const double *mu = m->mu + k * di, *P = m->prec + k * di * di;
        const double *A = m->gain + k * dout * di, *c = m->off + k * dout;
        double *pd = m->pd + k * di, *yk = m->yk + k * dout;
        double quad = 0.0;
        for (Py_ssize_t i = 0; i < di; i++) {
            double s = 0.0;
            for (Py_ssize_t j = 0; j < di; j++) s += P[i * di + j] * (x[j] - mu[j]);
            pd[i] = s;
            quad += (x[i] - mu[i]) * s;
        }
        for (Py_ssize_t i = 0; i < dout; i++) {
            double s = c[i];
            for (Py_ssize_t j = 0; j < di; j++) s += A[i * di + j] * x[j];
            yk[i] = s;
        }
        if (m->nu > 0.0) {
            /* t gates: -log gate = (nu + d)/2 log(1 + q/nu); its gradient weights P (x - mu) */
            const double w = (m->nu + (double)di) / (m->nu + quad);
            for (Py_ssize_t i = 0; i < di; i++) pd[i] *= w;
            m->h[k] = m->log_w[k] - 0.5 * (m->nu + (double)di) * log1p(quad / m->nu);
        } else {
            m->h[k] = m->log_w[k] - 0.5 * quad;
        }
        if (m->h[k] > max_log) max_log = m->h[k];
    }
    double total = 0.0;
    for (Py_ssize_t k = 0; k < K; k++) {
        m->h[k] = exp(m->h[k] - max_log);
        total += m->h[k];
    }
    for (Py_ssize_t k = 0; k < K; k++) m->h[k] /= total;
    for (Py_ssize_t i = 0; i < dout; i++) {
        double s = 0.0;
        for (Py_ssize_t k = 0; k < K; k++) s += m->h[k] * m->yk[k * dout + i];
        y[i] = s;
    }
    if (jac == NULL) return;
    for (Py_ssize_t j = 0; j < di; j++) {
        double s = 0.0;
        for (Py_ssize_t k = 0; k < K; k++) s += m->h[k] * m->pd[k * di + j];
        m->mean_pd[j] = s;
    }
    memset(jac, 0, sizeof(double) * (size_t)(dout * di));
    for (Py_ssize_t k = 0; k < K; k++) {
        const double hk = m->h[k];
        const double *A = m->gain + k * dout * di, *pd = m->pd + k * di, *yk = m->yk + k * dout;
        for (Py_ssize_t i = 0; i < dout; i++) {
            for (Py_ssize_t j = 0; j < di; j++) {
                /* h_k A_k + yhat_k (grad h_k)^T, grad h_k = h_k (mean_pd - pd_k) */
                jac[i * di + j] += hk * (A[i * di + j] + yk[i] * (m->mean_pd[j] - pd[j]));
            }
        }
    }
}

/* Solves (L L^T) z = rhs in place for the SPD matrix a (d, d), overwritten by L. 0 on success. */
static int cholesky_solve(double *a, double *rhs, Py_ssize_t d) {
    for (Py_ssize_t j = 0; j < d; j++) {
        double s = a[j * d + j];
        for (Py_ssize_t k = 0; k < j; k++) s -= a[j * d + k] * a[j * d + k];
        if (!(s > 0.0)) return -1; /* also catches NaN */
        const double ljj = sqrt(s);
        a[j * d + j] = ljj;
        for (Py_ssize_t i = j + 1; i < d; i++) {
            double t = a[i * d + j];
            for (Py_ssize_t k = 0; k < j; k++) t -= a[i * d + k] * a[j * d + k];
            a[i * d + j] = t / ljj;
        }
    }
    for (Py_ssize_t i = 0; i < d; i++) {
        double t = rhs[i];
        for (Py_ssize_t k = 0; k < i; k++) t -= a[i * d + k] * rhs[k];
        rhs[i] = t / a[i * d + i];
    }
    for (Py_ssize_t i = d - 1; i >= 0; i--) {
        double t = rhs[i];
        for (Py_ssize_t k = i + 1; k < d; k++) t -= a[k * d + i] * rhs[k];
        rhs[i] = t / a[i * d + i];
    }
    return 0;
}

static double cost_of(const double *res, const double *a, const double *prior, double mu, Py_ssize_t d) {
    double r2 = 0.0, p2 = 0.0;
    for (Py_ssize_t i = 0; i < d; i++) {
        r2 += res[i] * res[i];
        p2 += (a[i] - prior[i]) * (a[i] - prior[i]);
    }
    return r2 + mu * p2;
}

/* One point of SDSRM._newton; a (d) holds the start and receives the result. */
static void newton_point(Mixture *m, const double *target, double *a, const double *prior, long max_iter, double mu,
                         double tol, double step_tol, double *res, double *jac, double *work) {
    const Py_ssize_t d = m->di;
    double *y = work, *a_new = y + d, *res_new = a_new + d, *jac_new = res_new + d, *grad = jac_new + d * d,
           *lhs = grad + d;
    gmr_point(m, a, y, jac);
    for (Py_ssize_t i = 0; i < d; i++) res[i] = y[i] - target[i];
    double cost = cost_of(res, a, prior, mu, d);
    double lam = 1e-9, frob = 0.0;
    for (Py_ssize_t i = 0; i < d * d; i++) frob += jac[i] * jac[i];
    const double lam_floor = 1e-12 * (1.0 + frob);
    for (long it = 0; it < max_iter; it++) {
        if (!(cost > tol * tol && lam < 1e8)) break;
        for (Py_ssize_t j = 0; j < d; j++) {
            double s = mu * (a[j] - prior[j]);
            for (Py_ssize_t i = 0; i < d; i++) s += jac[i * d + j] * res[i];
            grad[j] = -s; /* the right-hand side of the step */
        }
        const double damping = lam + mu + lam_floor;
        for (Py_ssize_t i = 0; i < d; i++) {
            for (Py_ssize_t j = 0; j < d; j++) {
                double s = (i == j) ? damping : 0.0;
                for (Py_ssize_t k = 0; k < d; k++) s += jac[k * d + i] * jac[k * d + j];
                lhs[i * d + j] = s;
            }
        }
        if (cholesky_solve(lhs, grad, d) != 0) break; /* non-finite Jacobian: keep the best so far */
        double norm2 = 0.0;
        for (Py_ssize_t i = 0; i < d; i++) norm2 += grad[i] * grad[i];
        /* Cap the step: a GMR is only trustworthy about one data scale away. */
        const double norm = sqrt(norm2);
        const double shrink = fmin(1.0, 1.0 / fmax(norm, 1e-300));
        double step2 = 0.0;
        for (Py_ssize_t i = 0; i < d; i++) {
            grad[i] *= shrink;
            step2 += grad[i] * grad[i];
            a_new[i] = a[i] + grad[i];
        }
        gmr_point(m, a_new, y, jac_new);
        for (Py_ssize_t i = 0; i < d; i++) res_new[i] = y[i] - target[i];
        const double cost_new = cost_of(res_new, a_new, prior, mu, d);
        if (cost_new < cost) {
            memcpy(a, a_new, sizeof(double) * (size_t)d);
            memcpy(res, res_new, sizeof(double) * (size_t)d);
            memcpy(jac, jac_new, sizeof(double) * (size_t)(d * d));
            cost = cost_new;
            lam = fmax(lam * 0.1, lam_floor);
        } else {
            lam = lam * 10.0 + 1e-6;
        }
        if (step2 < step_tol * step_tol) lam = HUGE_VAL; /* converged to a minimum with a residual */
    }
}

static int check_size(const Py_buffer *buf, Py_ssize_t n, const char *name) {
    if (buf->len != n * (Py_ssize_t)sizeof(double)) {
        PyErr_Format(PyExc_ValueError, "%s has %zd bytes; expected %zd float64 values", name, buf->len, n);
        return -1;
    }
    return 0;
}

PyDoc_STRVAR(gmr_predict_doc,
             "gmr_predict(packed, K, d_in, d_out, nu, x, y, jac)\n\n"
             "GMR mean of the B points x (B, d_in) into y (B, d_out); if jac is not None, the Jacobian\n"
             "into jac (B, d_out, d_in). nu: degrees of freedom of t gates, 0 for Gaussian gates.\n"
             "All float64, C-contiguous; y and jac are written.");

static PyObject *gmr_predict(PyObject *self, PyObject *args) {
    Py_buffer packed, x, y, jac = {0};
    Py_ssize_t K, di, dout;
    double nu;
    PyObject *jac_obj;
    if (!PyArg_ParseTuple(args, "y*nnndy*w*O", &packed, &K, &di, &dout, &nu, &x, &y, &jac_obj)) return NULL;
    PyObject *result = NULL;
    Mixture m = {0};
    int have_jac = jac_obj != Py_None;
    if (have_jac && PyObject_GetBuffer(jac_obj, &jac, PyBUF_WRITABLE | PyBUF_C_CONTIGUOUS) != 0) goto done;
    if (mixture_init(&m, (const double *)packed.buf, packed.len / (Py_ssize_t)sizeof(double), K, di, dout, nu) != 0) goto done;
    Py_ssize_t B = x.len / (Py_ssize_t)sizeof(double) / di;
    if (check_size(&x, B * di, "x") || check_size(&y, B * dout, "y") || (have_jac && check_size(&jac, B * dout * di, "jac")))
        goto done;
    for (Py_ssize_t b = 0; b < B; b++) {
        gmr_point(&m, (const double *)x.buf + b * di, (double *)y.buf + b * dout,
                  have_jac ? (double *)jac.buf + b * dout * di : NULL);
    }
    result = Py_NewRef(Py_None);
done:
    mixture_free(&m);
    PyBuffer_Release(&packed);
    PyBuffer_Release(&x);
    PyBuffer_Release(&y);
    if (have_jac && jac.obj != NULL) PyBuffer_Release(&jac);
    return result;
}

PyDoc_STRVAR(newton_doc,
             "newton(packed, K, d, nu, target, a, prior, max_iter, mu, tol, step_tol, res, jac)\n\n"
             "SDSRM._newton for B points: a (B, d) holds the starts and receives the solutions; res\n"
             "(B, d) receives G(a) - target and jac (B, d, d) the Jacobian at a.");

static PyObject *newton(PyObject *self, PyObject *args) {
    Py_buffer packed, target, a, prior, res, jac;
    Py_ssize_t K, d;
    long max_iter;
    double nu, mu, tol, step_tol;
    if (!PyArg_ParseTuple(args, "y*nndy*w*y*ldddw*w*", &packed, &K, &d, &nu, &target, &a, &prior, &max_iter, &mu, &tol,
                          &step_tol, &res, &jac))
        return NULL;
    PyObject *result = NULL;
    Mixture m = {0};
    double *work = NULL;
    if (mixture_init(&m, (const double *)packed.buf, packed.len / (Py_ssize_t)sizeof(double), K, d, d, nu) != 0) goto done;
    Py_ssize_t B = a.len / (Py_ssize_t)sizeof(double) / d;
    if (check_size(&a, B * d, "a") || check_size(&target, B * d, "target") || check_size(&prior, B * d, "prior") ||
        check_size(&res, B * d, "res") || check_size(&jac, B * d * d, "jac"))
        goto done;
    work = (double *)malloc(sizeof(double) * (size_t)(5 * d + 2 * d * d));
    if (work == NULL) {
        PyErr_NoMemory();
        goto done;
    }
    for (Py_ssize_t b = 0; b < B; b++) {
        newton_point(&m, (const double *)target.buf + b * d, (double *)a.buf + b * d, (const double *)prior.buf + b * d,
                     max_iter, mu, tol, step_tol, (double *)res.buf + b * d, (double *)jac.buf + b * d * d, work);
    }
    result = Py_NewRef(Py_None);
done:
    free(work);
    mixture_free(&m);
    PyBuffer_Release(&packed);
    PyBuffer_Release(&target);
    PyBuffer_Release(&a);
    PyBuffer_Release(&prior);
    PyBuffer_Release(&res);
    PyBuffer_Release(&jac);
    return result;
}

static PyMethodDef methods[] = {
    {"gmr_predict", gmr_predict, METH_VARARGS, gmr_predict_doc},
    {"newton", newton, METH_VARARGS, newton_doc},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "sdsrm._native", "C kernels for GMR and the Newton inverse (see sdsrm/_native.c).", -1,
    methods,
};

PyMODINIT_FUNC PyInit__native(void) { return PyModule_Create(&module); }
