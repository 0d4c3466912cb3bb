;;; probe.el --- a headless Emacs (eglot) client for pfman-lsp  -*- lexical-binding: t -*-

;; Used by the client test (crates/pfman-lsp/tests/emacs.rs). It opens one file in a
;; `pfman-mode' buffer, connects eglot to the server, and prints what came back, one
;; step a line:
;;
;;   == emacs 28.2                 the Emacs that ran
;;   == eglot 1.9                  its eglot
;;   == server {"name":"pfman-lsp",...}   the initialize result's serverInfo
;;   == diagnostics(push) [...]    the last publishDiagnostics for the file
;;   == hover {...}                textDocument/hover at PROBE_LINE/PROBE_COL, JSON
;;   == definition [...]           textDocument/definition there
;;   == formatting "text"          with PROBE_FORMAT=1: the buffer's text after
;;                                 `eglot-format-buffer' applied the server's edits
;;   == done
;;
;; A diagnostic prints as "L:C-L:C sev=N message" (0-based, as the server sent it).
;; Exit status 0 when every step printed, 1 when the server could not be reached.
;;
;; Run as: emacs --batch -q -l editors/emacs/probe.el (`-q', not `-Q': Debian's
;; elpa-eglot is found by `package-initialize'), with
;;   PROBE_SERVER   the server command, words separated by spaces (required)
;;   PROBE_FILE     the file to open (required)
;;   PROBE_LINE     0-based line of the position requests (default 0)
;;   PROBE_COL      0-based column (characters; ASCII before it) (default 0)
;;   PROBE_TIMEOUT  seconds to wait for each step (default 20)
;;   PROBE_FORMAT   1 to format the buffer through the server at the end (default 0)

(package-initialize)
(require 'eglot)
(require 'json)

(defun probe-say (text)
  (princ (concat "== " text "\n")))

(defun probe-env (name default)
  (let ((v (getenv name)))
    (if (or (null v) (string= v "")) default v)))

(defun probe-json (value)
  (condition-case err
      (json-serialize value :null-object nil :false-object :json-false)
    (error (format "\"unencodable: %s\"" (error-message-string err)))))

(defun probe-fail (why)
  (probe-say (concat "error " why))
  (kill-emacs 1))

(define-derived-mode pfman-mode prog-mode "pfman"
  "A bare major mode for pfman shaders, for the probe.")

(defvar probe-pushed nil "publishDiagnostics params for the file, newest first.")

(advice-add 'eglot-handle-notification :before
            (lambda (_server method &rest params)
              (when (eq method 'textDocument/publishDiagnostics)
                (push params probe-pushed))))

(defun probe-brief (diagnostic)
  (let* ((range (plist-get diagnostic :range))
         (start (plist-get range :start))
         (end (plist-get range :end)))
    (format "%d:%d-%d:%d sev=%s %s"
            (plist-get start :line) (plist-get start :character)
            (plist-get end :line) (plist-get end :character)
            (plist-get diagnostic :severity)
            (replace-regexp-in-string "\n" " " (plist-get diagnostic :message)))))

(let* ((server-cmd (split-string (probe-env "PROBE_SERVER" "")))
       (path (probe-env "PROBE_FILE" ""))
       (line (string-to-number (probe-env "PROBE_LINE" "0")))
       (col (string-to-number (probe-env "PROBE_COL" "0")))
       (timeout (string-to-number (probe-env "PROBE_TIMEOUT" "20"))))
  (when (or (null server-cmd) (string= path ""))
    (probe-fail "set PROBE_SERVER and PROBE_FILE"))
  (probe-say (format "emacs %d.%d" emacs-major-version emacs-minor-version))
  (probe-say (concat "eglot " (or (ignore-errors
                                   (package-version-join
                                    (package-desc-version (cadr (assq 'eglot package-alist)))))
                                  "built-in")))
  (setq eglot-sync-connect t
        eglot-connect-timeout timeout
        eglot-autoreconnect nil)
  (find-file (expand-file-name path))
  (pfman-mode)
  (let* ((dir default-directory)
         (project (cons 'transient dir))
         ;; the file's folder is the project, even inside a git checkout (a test's
         ;; scratch folder under target/): eglot-current-server looks the buffer's
         ;; project up again, and must find the one the server was started for
         (project-find-functions (list (lambda (_dir) project)))
         (server (condition-case err
                     (eglot (list 'pfman-mode) project 'eglot-lsp-server server-cmd "pfman")
                   (error (probe-fail (error-message-string err))))))
    (unless (and server (eglot-current-server))
      (probe-fail "eglot did not connect"))
    (setq server (eglot-current-server))
    (probe-say (concat "server " (probe-json (plist-get (eglot--server-info server) :name))))
    (let ((deadline (+ (float-time) timeout))
          (uri (eglot--path-to-uri buffer-file-name)))
      (while (and (not (seq-find (lambda (p) (equal (plist-get p :uri) uri)) probe-pushed))
                  (< (float-time) deadline))
        (accept-process-output nil 0.1))
      (let ((last (seq-find (lambda (p) (equal (plist-get p :uri) uri)) probe-pushed)))
        (probe-say (concat "diagnostics(push) "
                           (if last
                               (probe-json (vconcat (mapcar #'probe-brief
                                                            (plist-get last :diagnostics))))
                             "TIMEOUT")))))
    (goto-char (point-min))
    (forward-line line)
    (forward-char col)
    (dolist (q '(("hover" . :textDocument/hover) ("definition" . :textDocument/definition)))
      (probe-say (concat (car q) " "
                         (condition-case err
                             (probe-json (jsonrpc-request server (cdr q)
                                                          (eglot--TextDocumentPositionParams)
                                                          :timeout timeout))
                           (error (concat "ERROR " (error-message-string err)))))))
    (when (string= (probe-env "PROBE_FORMAT" "0") "1")
      (probe-say (concat "formatting "
                         (condition-case err
                             (progn (eglot-format-buffer)
                                    (probe-json (buffer-substring-no-properties
                                                 (point-min) (point-max))))
                           (error (concat "ERROR " (error-message-string err)))))))
    (probe-say "done")
    (ignore-errors (eglot-shutdown server))))
(kill-emacs 0)

;;; probe.el ends here
