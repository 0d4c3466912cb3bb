-- probe.lua: a headless Neovim client for pfman-lsp, used by the client test
-- (crates/pfman-lsp/tests/nvim.rs). It opens one file with Neovim's built-in LSP client,
-- asks the server a fixed set of questions and prints what came back, one step a line:
--
--   == nvim 0.12.0                     the Neovim that ran
--   == server {"name":"pfman-lsp",…}   the server's initialize result serverInfo
--   == encoding utf-8                  the position encoding the client and server agreed on
--   == diagnostics(pull) [...]         textDocument/diagnostic, when the server offers it
--   == diagnostics(push) [...]         the last publishDiagnostics for the file, if any came
--   == hover {...}                     one line per request in PROBE_REQUESTS, JSON,
--   == definition [...]                or "ERROR why" / "UNSUPPORTED" / "TIMEOUT"
--   == codeAction "title"              codeAction: the first action with an edit, applied to
--   == buffer [...]                    the buffer (its lines after), then the file re-checked:
--   == recheck(pull) [...]             pulled again, or the push for the edited version
--   == completionText [...]            completionText: per item {label, text, format}, the
--                                      text a client inserts (textEdit, insertText or label)
--   == incomingCalls [...]             incomingCalls: the call hierarchy item at the position,
--                                      then its callers: per caller {name, line, calls}
--   == formatting "text"               the buffer's text after Neovim applied the
--                                      server's document formatting (JSON string)
--   == workspace {"uri":["E0101"],…}   the codes of the other files' diagnostics:
--                                      workspace/diagnostic when the server offers
--                                      it, else the pushes for files not opened
--   == done
--
-- A diagnostic prints as "L:C-L:C sev=N message" (0-based positions, in the agreed encoding).
-- It runs on Neovim 0.7 (Debian; vim.lsp.start_client) and on 0.8+ up to 0.12 (vim.lsp.start).
-- Exit status: 0 when every step printed, 1 when the server could not be started or
-- initialized (the reason is printed as "== error …"). Whether the answers are right is
-- for the test to decide: it reads this output.
--
-- Run as: nvim --headless --clean -c "luafile editors/nvim/probe.lua", with
--   PROBE_SERVER    the server command, words separated by spaces (required)
--   PROBE_FILE      the file to open (required)
--   PROBE_LINE      0-based line of the position requests (default 0)
--   PROBE_COL       0-based column of the position requests, in the agreed encoding (default 0)
--   PROBE_REQUESTS  comma-separated: hover, definition, references, completion,
--                   completionText, semanticTokens, documentSymbol, codeAction, incomingCalls,
--                   formatting, workspace
--                   (default hover)
--   PROBE_TIMEOUT   milliseconds to wait for each step (default 10000)

local function say(text)
  io.stdout:write("== ", text, "\n")
  io.stdout:flush()
end

local function setting(name, default)
  local v = os.getenv(name)
  if v == nil or v == "" then
    return default
  end
  return v
end

local encode = (vim.json and vim.json.encode) or vim.fn.json_encode
local function json(value)
  if value == nil then
    return "null"
  end
  local ok, text = pcall(encode, value)
  if ok then
    return text
  end
  return '"unencodable: ' .. tostring(text):gsub('"', "'") .. '"'
end

local function words(text, sep)
  local out = {}
  for w in string.gmatch(text, "[^" .. sep .. "]+") do
    table.insert(out, w)
  end
  return out
end

local function finish(code)
  if code == 0 then
    vim.cmd("qall!")
  else
    vim.cmd("cquit")
  end
end

local function give_up(why)
  say("error " .. why)
  finish(1)
end

local server = words(setting("PROBE_SERVER", ""), " ")
local path = setting("PROBE_FILE", "")
if #server == 0 or path == "" then
  return give_up("set PROBE_SERVER and PROBE_FILE")
end
path = vim.fn.fnamemodify(path, ":p")
local line = tonumber(setting("PROBE_LINE", "0")) or 0
local col = tonumber(setting("PROBE_COL", "0")) or 0
local timeout = tonumber(setting("PROBE_TIMEOUT", "10000")) or 10000
local requests = words(setting("PROBE_REQUESTS", "hover"), ",")

local v = vim.version()
say(string.format("nvim %d.%d.%d", v.major, v.minor, v.patch))

vim.cmd("edit " .. vim.fn.fnameescape(path))
local buf = vim.api.nvim_get_current_buf()
vim.bo[buf].filetype = "pfman"
local uri = vim.uri_from_bufnr(buf)

-- Every publishDiagnostics for this file, kept before Neovim's own handler sees it.
local pushed = {}
local pushed_others = {}
local initialized = false
local info = nil
local default_push = vim.lsp.handlers["textDocument/publishDiagnostics"]
local root = vim.fn.fnamemodify(path, ":h")
local config = {
  name = "pfman-probe",
  cmd = server,
  root_dir = root,
  workspace_folders = { { uri = vim.uri_from_fname(root), name = "probe" } },
  on_init = function(_, result)
    info = result and result.serverInfo
    initialized = true
  end,
  handlers = {
    ["textDocument/publishDiagnostics"] = function(err, result, ctx, cfg)
      if result and result.uri == uri then
        table.insert(pushed, result)
      elseif result then
        pushed_others[result.uri] = result.diagnostics
      end
      return default_push(err, result, ctx, cfg)
    end,
  },
}

local id
if vim.lsp.start then
  id = vim.lsp.start(config, { bufnr = buf })
else
  id = vim.lsp.start_client(config)
  if id then
    vim.lsp.buf_attach_client(buf, id)
  end
end
if not id then
  return give_up("could not start " .. table.concat(server, " "))
end
if not vim.wait(timeout, function()
  return initialized
end, 20) then
  return give_up("no initialize answer within " .. timeout .. " ms")
end
local client = vim.lsp.get_client_by_id(id)
if not client then
  return give_up("the server exited after initialize")
end
local caps = client.server_capabilities or client.resolved_capabilities or {}
say("server " .. json(info))
say("encoding " .. tostring(client.offset_encoding))

local function brief(diagnostics)
  local out = {}
  for _, d in ipairs(diagnostics or {}) do
    local s, e = d.range.start, d.range["end"]
    local message = string.gsub(d.message or "", "\n", " ")
    table.insert(out, string.format("%d:%d-%d:%d sev=%s %s", s.line, s.character, e.line, e.character,
      tostring(d.severity), message))
  end
  return out
end

-- One request to our client, synchronously: the result, or nil and why not.
local function ask(method, params)
  local answers, err = vim.lsp.buf_request_sync(buf, method, params, timeout)
  if not answers then
    return nil, (err and tostring(err)) or "TIMEOUT"
  end
  local answer = answers[id]
  if not answer then
    return nil, "TIMEOUT"
  end
  local failure = answer.err or answer.error
  if failure then
    return nil, "ERROR " .. json(failure)
  end
  return answer.result
end

local doc = { uri = uri }
-- the diagnostics last seen, as the server sent them (for codeAction's context)
local seen = {}
if caps.diagnosticProvider then
  local result, why = ask("textDocument/diagnostic", { textDocument = doc })
  seen = (result and result.items) or {}
  say("diagnostics(pull) " .. (why or json(brief(result and result.items))))
end
-- A push comes on its own after didOpen; a server that answers pulls need not send one.
local waited = caps.diagnosticProvider and math.min(timeout, 1000) or timeout
vim.wait(waited, function()
  return #pushed > 0
end, 20)
if #pushed > 0 then
  local last = pushed[#pushed]
  if not caps.diagnosticProvider then
    seen = last.diagnostics or {}
  end
  say("diagnostics(push) " .. json(brief(last.diagnostics)))
elseif not caps.diagnosticProvider then
  say("diagnostics(push) TIMEOUT")
end

local at = { textDocument = doc, position = { line = line, character = col } }
local questions = {
  hover = { "hoverProvider", "textDocument/hover", at },
  definition = { "definitionProvider", "textDocument/definition", at },
  completion = { "completionProvider", "textDocument/completion", at },
  completionText = { "completionProvider", "textDocument/completion", at },
  references = {
    "referencesProvider",
    "textDocument/references",
    { textDocument = doc, position = at.position, context = { includeDeclaration = true } },
  },
  semanticTokens = { "semanticTokensProvider", "textDocument/semanticTokens/full", { textDocument = doc } },
  documentSymbol = { "documentSymbolProvider", "textDocument/documentSymbol", { textDocument = doc } },
}
-- The first code action with an edit, applied as a user would, then the file
-- checked again: pulled, or the push for the buffer's new version.
local function code_action()
  local lines = vim.api.nvim_buf_line_count(buf)
  local result, why = ask("textDocument/codeAction", {
    textDocument = doc,
    range = { start = { line = 0, character = 0 }, ["end"] = { line = lines, character = 0 } },
    context = { diagnostics = seen },
  })
  if why then
    return say("codeAction " .. why)
  end
  local action = nil
  for _, a in ipairs(result or {}) do
    if a.edit then
      action = a
      break
    end
  end
  if not action then
    return say("codeAction NONE")
  end
  say("codeAction " .. json(action.title))
  local before = #pushed
  vim.lsp.util.apply_workspace_edit(action.edit, client.offset_encoding)
  say("buffer " .. json(vim.api.nvim_buf_get_lines(buf, 0, -1, false)))
  local version = vim.lsp.util.buf_versions[buf]
  if caps.diagnosticProvider then
    -- Neovim 0.10+ pulls by itself after a change, cancelling (and forgetting)
    -- pulls still running: let it send its own first, and ask again if ours was
    -- the one cancelled
    local again, why2
    for _ = 1, 3 do
      vim.wait(300, function()
        return false
      end, 20)
      again, why2 = ask("textDocument/diagnostic", { textDocument = doc })
      if not why2 then
        break
      end
    end
    say("recheck(pull) " .. (why2 or json(brief(again and again.items))))
  else
    local function fresh()
      for i = before + 1, #pushed do
        if pushed[i].version == version then
          return pushed[i]
        end
      end
    end
    vim.wait(timeout, function()
      return fresh() ~= nil
    end, 20)
    local p = fresh()
    say("recheck(push) " .. (p and json(brief(p.diagnostics)) or "TIMEOUT"))
  end
end

-- The call hierarchy item at the position, then who calls it.
local function incoming_calls()
  local items, why = ask("textDocument/prepareCallHierarchy", at)
  if why then
    return say("incomingCalls " .. why)
  end
  if not items or not items[1] then
    return say("incomingCalls NONE")
  end
  local calls, why2 = ask("callHierarchy/incomingCalls", { item = items[1] })
  if why2 then
    return say("incomingCalls " .. why2)
  end
  local out = {}
  for i, c in ipairs(calls or {}) do
    out[i] = { name = c.from.name, line = c.from.selectionRange.start.line, calls = #c.fromRanges }
  end
  say("incomingCalls " .. json(out))
end

-- Document formatting through Neovim's own command, which applies the edits to the
-- buffer; what is printed is the buffer's text afterwards.
local function format_buffer()
  if not caps.documentFormattingProvider then
    return "UNSUPPORTED"
  end
  if vim.lsp.buf.format then
    vim.lsp.buf.format({ bufnr = buf, timeout_ms = timeout, async = false })
  else
    vim.lsp.buf.formatting_sync(nil, timeout)
  end
  local lines = vim.api.nvim_buf_get_lines(buf, 0, -1, false)
  return json(table.concat(lines, "\n") .. "\n")
end

-- The codes of other files' diagnostics, by URI (files without any left out).
local function workspace_codes()
  local by_uri = {}
  local function add(u, diagnostics)
    local codes = {}
    for _, d in ipairs(diagnostics or {}) do
      table.insert(codes, d.code)
    end
    if #codes > 0 and u ~= uri then
      by_uri[u] = codes
    end
  end
  local provider = caps.diagnosticProvider
  if type(provider) == "table" and provider.workspaceDiagnostics then
    local result, why = ask("workspace/diagnostic", { previousResultIds = {} })
    if why then
      return why
    end
    for _, report in ipairs((result and result.items) or {}) do
      add(report.uri, report.items)
    end
  else
    vim.wait(math.min(timeout, 3000), function()
      return next(pushed_others) ~= nil
    end, 20)
    for u, diagnostics in pairs(pushed_others) do
      add(u, diagnostics)
    end
  end
  return json(by_uri)
end

for _, name in ipairs(requests) do
  local q = questions[name]
  if name == "incomingCalls" then
    if caps.callHierarchyProvider then
      incoming_calls()
    else
      say("incomingCalls UNSUPPORTED")
    end
  elseif name == "codeAction" then
    if caps.codeActionProvider then
      code_action()
    else
      say("codeAction UNSUPPORTED")
    end
  elseif name == "workspace" then
    say(name .. " " .. workspace_codes())
  elseif name == "formatting" then
    say(name .. " " .. format_buffer())
  elseif not q then
    say(name .. " UNKNOWN")
  elseif not caps[q[1]] then
    say(name .. " UNSUPPORTED")
  else
    local result, why = ask(q[2], q[3])
    if why then
      say(name .. " " .. why)
    else
      if name == "completion" and result then
        -- the labels only: the whole list is long
        local items = result.items or result
        local labels = {}
        for i, item in ipairs(items) do
          labels[i] = item.label
        end
        result = labels
      elseif name == "completionText" and result then
        -- what accepting each item inserts, and whether it is a snippet (2)
        local items = result.items or result
        local out = {}
        for i, item in ipairs(items) do
          local text = (item.textEdit and item.textEdit.newText) or item.insertText or item.label
          out[i] = { label = item.label, text = text, format = item.insertTextFormat or 1 }
        end
        result = out
      end
      say(name .. " " .. json(result))
    end
  end
end

say("done")
if client.stop then
  -- 0.10+: a method; 0.7: a function whose argument is `force`
  client.stop(client)
else
  vim.lsp.stop_client(id)
end
vim.wait(2000, function()
  return vim.lsp.get_client_by_id(id) == nil
end, 20)
finish(0)
